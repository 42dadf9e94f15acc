#include "candidates.h"

#include <algorithm>
#include <functional>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>

#include "seamap/geometry/rotation.h"

namespace seamap {

double OverlapProbability(const FootprintCamera& i, const FootprintCamera& j, const Eigen::Matrix<double, 6, 6>& cross,
                          const Eigen::Matrix3d& k, int width, int height, double min_overlap, int samples,
                          unsigned seed) {
  const Rigid3 ci = i.world_from_vehicle * i.vehicle_from_camera, cj = j.world_from_vehicle * j.vehicle_from_camera;
  const std::vector<Eigen::Vector2d> fi = Footprint(ci, k, width, height, i.floor_z);
  const std::vector<Eigen::Vector2d> fj = Footprint(cj, k, width, height, j.floor_z);
  if (fi.empty() || fj.empty()) return 0.0;
  // (north, east, yaw) of a camera centre under the vehicle's left perturbation (r, t).
  auto jacobian = [](const FootprintCamera& c) {
    Eigen::Matrix<double, 3, 6> a = Eigen::Matrix<double, 3, 6>::Zero();
    const Eigen::Vector3d lever = c.world_from_vehicle.rotation * c.vehicle_from_camera.translation;
    a.topLeftCorner<2, 3>() = -Skew(lever).topRows<2>();
    a.block<2, 2>(0, 3) = Eigen::Matrix2d::Identity();
    a(2, 2) = 1.0;
    return a;
  };
  const Eigen::Matrix<double, 3, 6> ai = jacobian(i), aj = jacobian(j);
  const Eigen::Matrix3d s_ij = ai * cross * aj.transpose();
  Eigen::Matrix3d s = ai * i.covariance * ai.transpose() + aj * j.covariance * aj.transpose() - s_ij - s_ij.transpose();
  s = 0.5 * (s + s.transpose()) + 1e-12 * Eigen::Matrix3d::Identity();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s);
  const Eigen::Matrix3d l = es.eigenvectors() * es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal();
  // Footprint j moves rigidly about its camera's ground point.
  const Eigen::Vector2d pivot = cj.translation.head<2>();
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  int hits = 0;
  std::vector<Eigen::Vector2d> moved(fj.size());
  for (int n = 0; n < samples; ++n) {
    const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d g = l * z;
    const Eigen::Rotation2Dd yaw(g.z());
    for (size_t v = 0; v < fj.size(); ++v) moved[v] = pivot + g.head<2>() + yaw * (fj[v] - pivot);
    if (FootprintOverlap(fi, moved) >= min_overlap) ++hits;
  }
  return static_cast<double>(hits) / samples;
}

namespace loops {

std::map<std::pair<int, int>, double> AppearanceCandidates(const LoopOptions& o, const std::vector<cv::Mat>& descriptors) {
  const int n = static_cast<int>(descriptors.size());
  cv::Mat all;
  for (const cv::Mat& d : descriptors) {
    if (!d.empty()) all.push_back(d);
  }
  std::map<std::pair<int, int>, double> out;
  if (all.rows < o.vocabulary_words) return out;
  if (all.type() != CV_32F) all.convertTo(all, CV_32F);  // ORB's bits as numbers: coarse, but k-means needs floats
  // k-means on at most 50 000 descriptors (a fixed stride and seed: deterministic).
  const int stride = std::max(1, all.rows / 50000);
  cv::Mat sample;
  for (int r = 0; r < all.rows; r += stride) sample.push_back(all.row(r));
  cv::setRNGSeed(o.seed);
  cv::BOWKMeansTrainer trainer(o.vocabulary_words, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-3),
                               1, cv::KMEANS_PP_CENTERS);
  trainer.add(sample);
  const cv::Mat vocabulary = trainer.cluster();
  cv::BOWImgDescriptorExtractor bow(cv::makePtr<cv::BFMatcher>(cv::NORM_L2));
  bow.setVocabulary(vocabulary);
  std::vector<Eigen::VectorXd> words(n, Eigen::VectorXd::Zero(o.vocabulary_words));
  Eigen::VectorXd document_frequency = Eigen::VectorXd::Zero(o.vocabulary_words);
  for (int k = 0; k < n; ++k) {
    if (descriptors[k].empty()) continue;
    cv::Mat d = descriptors[k], h;
    if (d.type() != CV_32F) d.convertTo(d, CV_32F);
    bow.compute(d, h);  // normalised word histogram
    for (int w = 0; w < o.vocabulary_words; ++w) words[k][w] = h.at<float>(0, w);
    for (int w = 0; w < o.vocabulary_words; ++w) document_frequency[w] += words[k][w] > 0;
  }
  for (int k = 0; k < n; ++k) {
    for (int w = 0; w < o.vocabulary_words; ++w) words[k][w] *= std::log(n / std::max(1.0, document_frequency[w]));
    if (words[k].norm() > 0) words[k].normalize();
  }
  for (int a = 0; a < n; ++a) {
    std::vector<std::pair<double, int>> scored;
    for (int b = 0; b < n; ++b) {
      if (std::abs(a - b) >= o.min_separation) scored.emplace_back(words[a].dot(words[b]), b);
    }
    const size_t top = std::min<size_t>(scored.size(), static_cast<size_t>(o.appearance_candidates));
    std::partial_sort(scored.begin(), scored.begin() + top, scored.end(), std::greater<>());
    for (size_t q = 0; q < top; ++q) {
      if (scored[q].first < o.appearance_min_similarity) break;
      out[{std::min(a, scored[q].second), std::max(a, scored[q].second)}] = scored[q].first;
    }
  }
  return out;
}

void FootprintCandidates(const LoopOptions& options, const MissionGraphInput& base, const FootprintModel& model,
                         const MissionGraphResult& g, const std::set<std::pair<int, int>>& tested,
                         std::vector<FootprintCamera>* cams, std::vector<std::pair<int, int>>* out) {
  const int n = static_cast<int>(base.pairs.size());
  cv::Mat centres(n, 2, CV_32F);
  std::vector<double> reach(n), sigma(n);
  double max_reach = 0, max_sigma = 0;
  for (int a = 0; a < n; ++a) {
    const PosePrior& p = base.priors[a];
    const double altitude = std::isfinite(p.altitude_m) && p.altitude_m > 0 ? p.altitude_m : model.median_altitude;
    FootprintCamera& cam = (*cams)[a];
    cam = {g.world_from_vehicle[a], base.vehicle_from_camera[a], g.covariance[a],
           g.world_from_vehicle[a].translation.z() + altitude};
    const Rigid3 c = g.world_from_vehicle[a] * base.vehicle_from_camera[a];
    const std::vector<Eigen::Vector2d> f = Footprint(c, model.k, model.width, model.height, cam.floor_z);
    Eigen::Vector2d centre = c.translation.head<2>();
    double radius = 0;
    for (const Eigen::Vector2d& v : f) radius = std::max(radius, (v - centre).norm());
    centres.at<float>(a, 0) = static_cast<float>(centre.x() - g.world_from_vehicle[0].translation.x());
    centres.at<float>(a, 1) = static_cast<float>(centre.y() - g.world_from_vehicle[0].translation.y());
    reach[a] = radius;
    sigma[a] = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(g.covariance[a].block<2, 2>(3, 3))
                             .eigenvalues()
                             .maxCoeff());
    max_reach = std::max(max_reach, radius);
    max_sigma = std::max(max_sigma, sigma[a]);
  }
  cv::flann::Index index(centres, cv::flann::KDTreeIndexParams(1));
  for (int a = 0; a < n; ++a) {
    const double r = reach[a] + max_reach + 4 * (sigma[a] + max_sigma);
    std::vector<int> found;
    std::vector<float> dist;
    const cv::Mat query = centres.row(a);
    const int count = index.radiusSearch(query, found, dist, static_cast<float>(r * r), n, cv::flann::SearchParams(64));
    for (int q = 0; q < std::min<int>(count, static_cast<int>(found.size())); ++q) {
      const int b = found[q];
      if (b - a >= options.min_separation && !tested.count({a, b})) out->emplace_back(a, b);
    }
  }
}

std::vector<Hypothesis> Hypothesise(const LoopOptions& options, const FootprintModel& model,
                                    const MissionGraphResult& g, const std::vector<FootprintCamera>& cams,
                                    bool footprints, int round, const std::map<std::pair<int, int>, double>& similar,
                                    const std::set<std::pair<int, int>>& tested) {
  std::vector<Hypothesis> hypotheses;
  for (size_t c = 0; c < g.cross_pairs.size(); ++c) {
    const auto [a, b] = g.cross_pairs[c];
    if (tested.count({a, b})) continue;
    const double p = footprints ? OverlapProbability(cams[a], cams[b], g.cross_covariance[c], model.k, model.width,
                                                     model.height, options.min_overlap, 200,
                                                     static_cast<unsigned>(options.seed))
                                : NAN;
    auto it = round == 0 ? similar.find({a, b}) : similar.end();
    if (p >= options.min_probability) {
      hypotheses.push_back({a, b, p, it == similar.end() ? NAN : it->second, false});
    } else if (it != similar.end()) {
      hypotheses.push_back({a, b, p, it->second, true});
    }
  }
  // The most probable first, then the most similar; the budget cuts the tail.
  std::sort(hypotheses.begin(), hypotheses.end(), [](const Hypothesis& x, const Hypothesis& y) {
    const double px = std::isfinite(x.probability) && !x.appearance ? x.probability : -1;
    const double py = std::isfinite(y.probability) && !y.appearance ? y.probability : -1;
    if (px != py) return px > py;
    const double sx = std::isfinite(x.similarity) ? x.similarity : -1,
                 sy = std::isfinite(y.similarity) ? y.similarity : -1;
    if (sx != sy) return sx > sy;
    return std::make_pair(x.from, x.to) < std::make_pair(y.from, y.to);
  });
  if (static_cast<int>(hypotheses.size()) > options.max_hypotheses) hypotheses.resize(options.max_hypotheses);
  return hypotheses;
}

}  // namespace loops
}  // namespace seamap
