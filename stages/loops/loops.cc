#include "seamap/loops/loops.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "seamap/camera/highpass.h"
#include "seamap/camera/stereo_motion.h"
#include "seamap/camera/triangulation.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/geometry/rotation.h"
#include "candidates.h"

namespace seamap {

using loops::AppearanceCandidates;
using loops::FootprintCandidates;
using loops::FootprintModel;
using loops::Hypothesis;
using loops::Hypothesise;

const OptionTable& LoopOptions::Table() {
  static const OptionTable table = OptionTable(
      "loops", "loop closures (after odometry): hypotheses from the pose uncertainty, verified by stereo matching", {
      {"min_overlap", &LoopOptions::min_overlap, "", Range::OpenClosed(0, 1), 0.3,
       "footprint overlap (fraction of the smaller footprint) that counts as overlapping"},
      {"min_probability", &LoopOptions::min_probability, "", Range::OpenClosed(0, 1), 0.05,
       "test a pair when its probability of overlapping, P(overlap >= min_overlap), is at least this (from the joint "
       "distribution of the two poses)"},
      {"min_separation", &LoopOptions::min_separation, "", Range::AtLeast(2), 2,
       "pairs apart at least (2: every non-consecutive pair)"},
      {"max_hypotheses", &LoopOptions::max_hypotheses, "", Range::AtLeast(1), 20000,
       "hypotheses verified per round at most, the most probable first"},
      {"max_rounds", &LoopOptions::max_rounds, "", Range::Closed(1, 100), 4,
       "rounds of optimise, hypothesise and verify at most; stops earlier when a round accepts no new loop"},
      {"appearance", &LoopOptions::appearance, "", Choices{"auto", "always", "never"}, "auto",
       "appearance-only candidates (a bag of visual words over the features: OpenCV's k-means vocabulary, tf-idf "
       "weighted, cosine similarity): auto (for missions without navigation or altitude), always or never"},
      {"footprint_candidates", &LoopOptions::footprint_candidates, "", Range(), true,
       "candidates from the footprints' overlap probability (false: appearance only, for navigation too poor to "
       "trust)"},
      {"vocabulary_words", &LoopOptions::vocabulary_words, "", Range::Closed(16, 100000), 256,
       "visual words of the vocabulary (k-means)"},
      {"appearance_candidates", &LoopOptions::appearance_candidates, "", Range::AtLeast(1), 5,
       "most similar images per image to test"},
      {"appearance_min_similarity", &LoopOptions::appearance_min_similarity, "", Range::Closed(0, 1), 0.05,
       "cosine similarity of the tf-idf word vectors to test a pair"},
      {"features", &LoopOptions::features, "", Choices{"sift", "orb"}, "sift", "wide-baseline features"},
      {"max_features", &LoopOptions::max_features, "", Range::AtLeast(50), 1500, "features per left image at most"},
      {"ratio", &LoopOptions::ratio, "", Range::Open(0, 1), 0.8, "Lowe's ratio test of descriptor matches"},
      {"guided", &LoopOptions::guided, "", Range(), true,
       "guided matching: a feature's match is sought only within 3 sigma of where the graph's predicted relative "
       "pose puts it, the ratio test among those (small survey: recall 99.1 -> 100 %)"},
      {"min_inliers", &LoopOptions::min_inliers, "", Range::AtLeast(6), 25, "registration inliers to accept a loop"},
      {"min_spread", &LoopOptions::min_spread, "", Range::Closed(0, 1), 0.05,
       "inliers' bounding box over the image area to accept a loop"},
      {"gate_chi2", &LoopOptions::gate_chi2, "", Range::Above(0), 35.89,
       "chi-square gate of the measured vs predicted relative pose (6 dof; 35.89 = 0.99999: at 0.999 the medium "
       "survey lost 85 true loops at 22.5-25, and no measured loop came above 35.9)"},
      {"sigma_px", &LoopOptions::sigma_px, "px", Range::Above(0), 1.0, "wide-baseline feature position noise"},
      {"refine", &LoopOptions::refine, "", Range(), true,
       "refine each loop: corners tracked by KLT from the coarse (wide-baseline) motion into the other pair's derotated "
       "image, and the motion estimated again from them"},
      {"refined_sigma_px", &LoopOptions::refined_sigma_px, "px", Range::Above(0), 0.3,
       "position noise of the refined (KLT) correspondences"},
      {"track_points", &LoopOptions::track_points, "", Range::Closed(0, 100000), 100,
       "each accepted loop's inlier points kept as tracks for the bundle adjustment (evenly through the inliers)"},
      {"threads", &LoopOptions::threads, "", Range::Closed(1, 256), 2, "threads of feature extraction and matching"},
      {"seed", &LoopOptions::seed, "", Range(), 1, "seed of RANSAC and of the overlap probability's samples"},
  });
  return table;
}

LoopOptions::LoopOptions() { Table().SetDefaults(this); }
// The mission graph's options are the `optimize` section's (their own table and messages).
bool LoopOptions::Check(std::string* why) const { return Table().Check(*this, why) && graph.Check(why); }

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// A stereo pair's wide-baseline features: left descriptors with a stereo
// match, triangulated in the rectified left frame.
struct StereoView {
  cv::Mat descriptors;
  std::vector<Eigen::Vector3d> observation;  // (u_left, v, u_right), rectified
  std::vector<TriangulatedPoint> point;
};

// A loop's inlier point: its raw observation (u_left, v_left, u_right,
// v_right) in either pair.
struct LoopPoint {
  Eigen::Vector4d from, to;
};

class Verifier {
 public:
  Verifier(const LoopOptions& options, const StereoRig& rig, const std::vector<ImagePair>& pairs)
      : options_(options), pairs_(pairs), rig_(rig), rect_(ComputeRectification(rig)), maps_(ComputeRectificationMaps(rig, rect_)) {
    camera_ = {rect_.rectified.fx, rect_.rectified.fy, rect_.rectified.cx, rect_.rectified.cy, rect_.baseline_m};
    s_rect_ = Rigid3(rect_.rect_left_from_left.rotation, Eigen::Vector3d::Zero());
  }

  // Extracts the features of the pairs that are not yet cached.
  void Prepare(const std::set<int>& wanted) {
    std::vector<int> todo;
    for (int k : wanted) {
      if (!views_.count(k)) todo.push_back(k);
    }
    if (todo.empty()) return;
    std::vector<StereoView> made(todo.size());
    Progress progress("loop features", static_cast<int64_t>(todo.size()));
    cv::parallel_for_(cv::Range(0, static_cast<int>(todo.size())), [&](const cv::Range& range) {
      for (int t = range.start; t < range.end; ++t) {
        made[t] = Extract(todo[t]);
        progress.Tick();
      }
    });
    for (size_t t = 0; t < todo.size(); ++t) views_[todo[t]] = std::move(made[t]);
  }

  // Matches pair `from` to pair `to`; fills matches, inliers, spread and, on
  // success, the raw left cameras' motion (to in from) with its covariance
  // and up to options.track_points of the inliers. With options.guided, a
  // feature's match is sought only within 3 sigma of where the predicted
  // motion (raw left cameras, to in from, with its covariance) puts it.
  bool Measure(int from, int to, const Rigid3& predicted, const Matrix6d& predicted_covariance, LoopClosure* loop,
               std::vector<LoopPoint>* points) const {
    const StereoView& a = views_.at(from);
    const StereoView& b = views_.at(to);
    if (a.descriptors.rows < options_.min_inliers || b.descriptors.rows < options_.min_inliers) {
      loop->reason = "too few stereo features";
      return false;
    }
    cv::BFMatcher matcher(options_.features == "sift" ? cv::NORM_L2 : cv::NORM_HAMMING);
    std::vector<std::vector<cv::DMatch>> knn;
    if (options_.guided) {
      const Rigid3 p = s_rect_ * predicted * s_rect_.Inverse();  // in the rectified frames
      const Matrix6d c = RotateCovariance(predicted_covariance, s_rect_.RotationMatrix());
      const double sigma_r = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c.topLeftCorner<3, 3>()).eigenvalues().maxCoeff());
      const double sigma_t = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c.bottomRightCorner<3, 3>()).eigenvalues().maxCoeff());
      const Eigen::Matrix3d r_to_from = p.RotationMatrix().transpose();
      cv::Mat mask(a.descriptors.rows, b.descriptors.rows, CV_8U, cv::Scalar(0));
      for (int i = 0; i < a.descriptors.rows; ++i) {
        const Eigen::Vector3d x = r_to_from * (a.point[i].point - p.translation);
        if (x.z() <= 0.05) continue;
        const double u = camera_.fx * x.x() / x.z() + camera_.cx, v = camera_.fy * x.y() / x.z() + camera_.cy;
        const double radius = 3 * camera_.fx * (sigma_t / x.z() + sigma_r) + 8;
        for (int j = 0; j < b.descriptors.rows; ++j) {
          const double du = b.observation[j].x() - u, dv = b.observation[j].y() - v;
          mask.at<uchar>(i, j) = du * du + dv * dv <= radius * radius;
        }
      }
      matcher.knnMatch(a.descriptors, b.descriptors, knn, 2, mask);
    } else {
      matcher.knnMatch(a.descriptors, b.descriptors, knn, 2);
    }
    std::vector<Correspondence> c;
    for (const auto& m : knn) {
      if (m.size() < 2 || m[0].distance >= options_.ratio * m[1].distance) continue;
      Correspondence k;
      k.obs_from = a.observation[m[0].queryIdx];
      k.obs_to = b.observation[m[0].trainIdx];
      k.p_from = a.point[m[0].queryIdx].point;
      k.c_from = a.point[m[0].queryIdx].covariance;
      k.p_to = b.point[m[0].trainIdx].point;
      k.c_to = b.point[m[0].trainIdx].covariance;
      c.push_back(k);
    }
    loop->matches = static_cast<int>(c.size());
    if (loop->matches < options_.min_inliers) {
      loop->reason = fmt::format("{} matches < {}", loop->matches, options_.min_inliers);
      return false;
    }
    MotionOptions mo;
    mo.objective = "reprojection";
    mo.sigma_px = options_.sigma_px;
    mo.ransac_iterations = 500;
    mo.min_inliers = options_.min_inliers;
    mo.min_inlier_fraction = 0.1;
    mo.max_refine_points = 400;
    mo.estimate_offset = false;
    std::mt19937 rng(static_cast<unsigned>(options_.seed) * 1000003u + static_cast<unsigned>(from) * 7919u +
                     static_cast<unsigned>(to));
    MotionEstimate m = EstimateMotion(c, camera_, mo, &rng);
    loop->inliers = m.inliers;
    if (!m.ok) {
      loop->reason = "registration: " + m.reason;
      return false;
    }
    if (options_.refine) {
      // Precise correspondences from the coarse motion: KLT on corners,
      // into the other image turned to this one's orientation.
      std::vector<Correspondence> fine = Refine(from, to, m.to_in_from);
      mo.sigma_px = options_.refined_sigma_px;
      const MotionEstimate r = EstimateMotion(fine, camera_, mo, &rng);
      if (!r.ok) {
        loop->reason = "refinement: " + r.reason;
        return false;
      }
      m = r;
      c = std::move(fine);
      loop->matches = static_cast<int>(c.size());
      loop->inliers = m.inliers;
    }
    double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
    for (int k : m.inlier_index) {
      u0 = std::min(u0, c[k].obs_from.x());
      u1 = std::max(u1, c[k].obs_from.x());
      v0 = std::min(v0, c[k].obs_from.y());
      v1 = std::max(v1, c[k].obs_from.y());
    }
    loop->spread = m.inlier_index.empty()
                       ? 0.0
                       : (u1 - u0) * (v1 - v0) / (static_cast<double>(rect_.rectified.width) * rect_.rectified.height);
    if (loop->spread < options_.min_spread) {
      loop->reason = fmt::format("inliers spread over {:.3f} of the image < {:.3f}", loop->spread, options_.min_spread);
      return false;
    }
    loop->to_in_from = s_rect_.Inverse() * m.to_in_from * s_rect_;
    loop->covariance = RotateCovariance(m.covariance, s_rect_.RotationMatrix().transpose());
    points->clear();
    const size_t count = std::min(m.inlier_index.size(), static_cast<size_t>(options_.track_points));
    auto raw = [&](const Eigen::Vector3d& o) {
      const Eigen::Vector2d l = RawLeftPixel(rig_, rect_, o.head<2>()), r = RawRightPixel(rig_, rect_, {o.z(), o.y()});
      return Eigen::Vector4d(l.x(), l.y(), r.x(), r.y());
    };
    for (size_t q = 0; q < count; ++q) {
      const Correspondence& k = c[m.inlier_index[q * m.inlier_index.size() / count]];
      points->push_back({raw(k.obs_from), raw(k.obs_to)});
    }
    return true;
  }

  size_t cached() const { return views_.size(); }
  const cv::Mat& Descriptors(int k) const { return views_.at(k).descriptors; }

 private:
  // Pair k's rectified grey images.
  void Rectified(int k, cv::Mat* left, cv::Mat* right) const {
    const ImagePair& pair = pairs_[k];
    cv::Mat l = cv::imread(pair.left, cv::IMREAD_GRAYSCALE), r = cv::imread(pair.right, cv::IMREAD_GRAYSCALE);
    if (l.empty()) throw IoError(pair.left, "cannot read the image");
    if (r.empty()) throw IoError(pair.right, "cannot read the image");
    RectifyPair(maps_, l, r, left, right);
  }

  // The same, high-passed (for KLT).
  void Load(int k, cv::Mat* left, cv::Mat* right) const {
    cv::Mat lr, rr;
    Rectified(k, &lr, &rr);
    HighPass(lr, 6.0, left);
    HighPass(rr, 6.0, right);
  }

  // KLT with a forward-backward check: `to` is the initial guess and the result.
  static std::vector<bool> Track(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Point2f>& from,
                                 std::vector<cv::Point2f>* to, int levels) {
    std::vector<bool> ok(from.size(), false);
    if (from.empty()) return ok;
    std::vector<uchar> s1, s2;
    std::vector<float> e;
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    cv::calcOpticalFlowPyrLK(a, b, from, *to, s1, e, cv::Size(21, 21), levels, term, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<cv::Point2f> back = from;
    cv::calcOpticalFlowPyrLK(b, a, *to, back, s2, e, cv::Size(21, 21), levels, term, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t k = 0; k < from.size(); ++k) {
      const cv::Point2f d = back[k] - from[k];
      ok[k] = s1[k] && s2[k] && d.dot(d) < 0.25 && (*to)[k].x >= 0 && (*to)[k].y >= 0 && (*to)[k].x < b.cols - 1 &&
              (*to)[k].y < b.rows - 1;
    }
    return ok;
  }

  // Corners of pair `from`'s left image, matched in stereo and tracked into
  // pair `to` (its left image warped by the infinite homography of the
  // coarse rotation, so the patches keep their orientation), then matched in
  // stereo there: correspondences in the rectified frames.
  std::vector<Correspondence> Refine(int from, int to, const Rigid3& coarse) const {
    cv::Mat fl, fr, tl, tr;
    Load(from, &fl, &fr);
    Load(to, &tl, &tr);
    const double fx = rect_.rectified.fx, b = rect_.baseline_m;
    const Eigen::Matrix3d k = rect_.rectified.K();
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(fl, corners, 1000, 0.005, 7, cv::noArray(), 5);
    // Stereo in `from`: the disparity guessed from the coarse points' depth
    // is refined by KLT along the row.
    std::vector<Correspondence> out;
    auto stereo = [&](const cv::Mat& l, const cv::Mat& r, const std::vector<cv::Point2f>& at,
                      const std::vector<double>& depth, std::vector<TriangulatedPoint>* points) {
      std::vector<cv::Point2f> right(at.size());
      for (size_t q = 0; q < at.size(); ++q) right[q] = at[q] - cv::Point2f(static_cast<float>(fx * b / depth[q]), 0);
      const std::vector<bool> ok = Track(l, r, at, &right, 2);
      points->assign(at.size(), TriangulatedPoint{});
      for (size_t q = 0; q < at.size(); ++q) {
        if (!ok[q] || std::abs(right[q].y - at[q].y) > 1.0) continue;
        (*points)[q] = TriangulateRectified(rect_.rectified, b, {at[q].x, at[q].y}, right[q].x, options_.refined_sigma_px);
      }
      return right;
    };
    const Eigen::Matrix3d r_to_from = coarse.RotationMatrix().transpose();
    // The coarse depth of the scene (median of the first stereo view's points).
    std::vector<double> z;
    for (const TriangulatedPoint& p : views_.at(from).point) z.push_back(p.point.z());
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    const double median_z = z.empty() ? 2.0 : z[z.size() / 2];
    std::vector<TriangulatedPoint> pf;
    const std::vector<cv::Point2f> fr_px = stereo(fl, fr, corners, std::vector<double>(corners.size(), median_z), &pf);
    // Into `to`: predicted by the coarse motion, tracked in the derotated image.
    Eigen::Matrix3d h_e = k * r_to_from * k.inverse();  // from-pixel -> to-pixel (rotation only)
    cv::Mat h(3, 3, CV_64F);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) h.at<double>(i, j) = h_e(i, j);
    cv::Mat warped;
    cv::warpPerspective(tl, warped, h, tl.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 128);
    std::vector<cv::Point2f> from_px, in_warped;
    std::vector<int> index;
    const Eigen::Matrix3d h_inverse = h_e.inverse();
    for (size_t q = 0; q < corners.size(); ++q) {
      if (!pf[q].valid) continue;
      const Eigen::Vector3d p_to = r_to_from * (pf[q].point - coarse.translation);
      if (p_to.z() <= 0.1) continue;
      const Eigen::Vector3d w = h_inverse * (k * p_to);
      from_px.push_back(corners[q]);
      in_warped.emplace_back(static_cast<float>(w.x() / w.z()), static_cast<float>(w.y() / w.z()));
      index.push_back(static_cast<int>(q));
    }
    const std::vector<bool> tracked = Track(fl, warped, from_px, &in_warped, 2);
    std::vector<cv::Point2f> to_px;
    std::vector<double> to_depth;
    std::vector<int> to_index;
    for (size_t q = 0; q < from_px.size(); ++q) {
      if (!tracked[q]) continue;
      const Eigen::Vector3d x = h_e * Eigen::Vector3d(in_warped[q].x, in_warped[q].y, 1.0);
      const cv::Point2f p(static_cast<float>(x.x() / x.z()), static_cast<float>(x.y() / x.z()));
      if (p.x < 1 || p.y < 1 || p.x > tl.cols - 2 || p.y > tl.rows - 2) continue;
      to_px.push_back(p);
      to_depth.push_back((r_to_from * (pf[index[q]].point - coarse.translation)).z());
      to_index.push_back(index[q]);
    }
    std::vector<TriangulatedPoint> pt;
    const std::vector<cv::Point2f> tr_px = stereo(tl, tr, to_px, to_depth, &pt);
    for (size_t q = 0; q < to_px.size(); ++q) {
      if (!pt[q].valid) continue;
      const int a = to_index[q];
      Correspondence c;
      c.obs_from = Eigen::Vector3d(corners[a].x, corners[a].y, fr_px[a].x);
      c.obs_to = Eigen::Vector3d(to_px[q].x, to_px[q].y, tr_px[q].x);
      c.p_from = pf[a].point;
      c.c_from = pf[a].covariance;
      c.p_to = pt[q].point;
      c.c_to = pt[q].covariance;
      out.push_back(c);
    }
    return out;
  }

  StereoView Extract(int index) const {
    const ImagePair& pair = pairs_[index];
    cv::Mat l, r;
    Rectified(index, &l, &r);
    cv::Ptr<cv::Feature2D> detector;
    if (options_.features == "sift") {
      // A low contrast threshold: seafloor imagery is low in contrast.
      detector = cv::SIFT::create(options_.max_features, 3, 0.01);
    } else {
      detector = cv::ORB::create(options_.max_features);
    }
    std::vector<cv::KeyPoint> kl, kr;
    cv::Mat dl, dr;
    detector->detectAndCompute(l, cv::noArray(), kl, dl);
    detector->detectAndCompute(r, cv::noArray(), kr, dr);
    // Right features by image row, to match along the rectified rows.
    std::vector<std::vector<int>> by_row(static_cast<size_t>(r.rows));
    for (size_t k = 0; k < kr.size(); ++k) {
      const int row = std::clamp(static_cast<int>(std::lround(kr[k].pt.y)), 0, r.rows - 1);
      by_row[row].push_back(static_cast<int>(k));
    }
    const int norm = options_.features == "sift" ? cv::NORM_L2 : cv::NORM_HAMMING;
    StereoView view;
    std::vector<int> keep, candidates;
    std::vector<cv::Point2f> right_of;
    for (size_t k = 0; k < kl.size(); ++k) {
      const cv::Point2f p = kl[k].pt;
      double best = 1e30, second = 1e30;
      int best_index = -1;
      const int row = static_cast<int>(std::lround(p.y));
      for (int y = std::max(0, row - 2); y <= std::min(r.rows - 1, row + 2); ++y) {
        for (int m : by_row[y]) {
          const cv::Point2f q = kr[m].pt;
          const double d = p.x - q.x;
          if (std::abs(q.y - p.y) > 1.5 || d < 1.0 || d > l.cols / 2.0) continue;
          const double dist = cv::norm(dl.row(static_cast<int>(k)), dr.row(m), norm);
          if (dist < best) {
            second = best;
            best = dist;
            best_index = m;
          } else if (dist < second) {
            second = dist;
          }
        }
      }
      if (best_index < 0 || best >= options_.ratio * second) continue;
      candidates.push_back(static_cast<int>(k));
      right_of.push_back(kr[best_index].pt);
    }
    // The right positions refined by KLT from the left patch (independent
    // detections disagree by a fraction of a pixel, which is centimetres of depth).
    std::vector<cv::Point2f> left_points, refined = right_of;
    for (int c : candidates) left_points.push_back(kl[c].pt);
    std::vector<uchar> status;
    std::vector<float> error;
    if (!left_points.empty()) {
      cv::calcOpticalFlowPyrLK(l, r, left_points, refined, status, error, cv::Size(15, 15), 0,
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    }
    for (size_t c = 0; c < candidates.size(); ++c) {
      const cv::Point2f p = left_points[c], q = refined[c];
      if (!status[c] || std::abs(q.y - p.y) > 1.0 || (q - right_of[c]).dot(q - right_of[c]) > 4.0) continue;
      const TriangulatedPoint t = TriangulateRectified(rect_.rectified, rect_.baseline_m, Eigen::Vector2d(p.x, p.y),
                                                       q.x, options_.sigma_px);
      if (!t.valid) continue;
      keep.push_back(candidates[c]);
      view.observation.emplace_back(p.x, p.y, q.x);
      view.point.push_back(t);
    }
    spdlog::debug("{}: {} left and {} right features, {} matched in stereo", pair.left, kl.size(), kr.size(), keep.size());
    view.descriptors = cv::Mat(static_cast<int>(keep.size()), dl.cols, dl.type());
    for (size_t k = 0; k < keep.size(); ++k) dl.row(keep[k]).copyTo(view.descriptors.row(static_cast<int>(k)));
    return view;
  }

  const LoopOptions& options_;
  const std::vector<ImagePair>& pairs_;
  StereoRig rig_;
  StereoRectification rect_;
  RectificationMaps maps_;
  RectifiedCamera camera_;
  Rigid3 s_rect_;
  std::map<int, StereoView> views_;
};

// Appearance candidates for round 0 over every pair's features (extracted
// here), the time taken added to `seconds`.
std::map<std::pair<int, int>, double> SimilarPairs(const LoopOptions& options, int n, Verifier* verifier,
                                                   double* seconds) {
  const Timer t_appearance;
  std::set<int> every;
  for (int a = 0; a < n; ++a) every.insert(a);
  verifier->Prepare(every);
  std::vector<cv::Mat> descriptors;
  for (int a = 0; a < n; ++a) descriptors.push_back(verifier->Descriptors(a));
  std::map<std::pair<int, int>, double> similar = AppearanceCandidates(options, descriptors);
  *seconds += t_appearance.ElapsedSeconds();
  spdlog::info("appearance: {} candidate pairs from a {}-word vocabulary ({:.1f} s)", similar.size(),
               options.vocabulary_words, t_appearance.ElapsedSeconds());
  return similar;
}

// The verified hypotheses (in their order) and the accepted ones' inlier points.
struct Verified {
  std::vector<LoopClosure> found;
  std::vector<std::vector<LoopPoint>> found_points;
};

// Verifies the hypotheses of round `round` in parallel (each hypothesis'
// RANSAC seeded by its pairs): the relative pose that `verifier` measures,
// gated by chi-square against the one the graph `g` predicts.
Verified VerifyHypotheses(const LoopOptions& options, const MissionGraphInput& base, const MissionGraphResult& g,
                          const std::vector<Hypothesis>& hypotheses, int round, Verifier* verifier) {
  const std::vector<ImagePair>& pairs = base.pairs;
  std::set<int> wanted;
  for (const Hypothesis& h : hypotheses) {
    wanted.insert(h.from);
    wanted.insert(h.to);
  }
  verifier->Prepare(wanted);
  std::vector<LoopClosure> found(hypotheses.size());
  std::vector<std::vector<LoopPoint>> found_points(hypotheses.size());
  std::map<std::pair<int, int>, size_t> cross_index;
  for (size_t c = 0; c < g.cross_pairs.size(); ++c) cross_index[g.cross_pairs[c]] = c;
  Progress progress("loop hypotheses", static_cast<int64_t>(hypotheses.size()));
  cv::parallel_for_(cv::Range(0, static_cast<int>(hypotheses.size())), [&](const cv::Range& range) {
    for (int h = range.start; h < range.end; ++h) {
      const Hypothesis& hyp = hypotheses[h];
      LoopClosure& l = found[h];
      l.from = hyp.from;
      l.to = hyp.to;
      l.left_from = fs::path(pairs[hyp.from].left).filename().string();
      l.left_to = fs::path(pairs[hyp.to].left).filename().string();
      l.round = round;
      l.probability = hyp.probability;
      l.similarity = hyp.similarity;
      l.source = hyp.appearance ? "appearance" : "footprint";
      Rigid3 predicted;
      Matrix6d predicted_covariance;
      RelativeCameraPose(g.world_from_vehicle[hyp.from], g.world_from_vehicle[hyp.to],
                         base.vehicle_from_camera[hyp.from], base.vehicle_from_camera[hyp.to], g.covariance[hyp.from],
                         g.covariance[hyp.to], g.cross_covariance[cross_index.at({hyp.from, hyp.to})], &predicted,
                         &predicted_covariance);
      if (verifier->Measure(hyp.from, hyp.to, predicted, predicted_covariance, &l, &found_points[h])) {
        Eigen::Matrix<double, 6, 1> e;
        e.head<3>() =
            RotationVector(Eigen::Matrix3d(l.to_in_from.RotationMatrix() * predicted.RotationMatrix().transpose()));
        e.tail<3>() = l.to_in_from.translation - predicted.translation;
        l.chi2 = e.dot((l.covariance + predicted_covariance).ldlt().solve(e));
        l.accepted = l.chi2 <= options.gate_chi2;
        if (!l.accepted) l.reason = fmt::format("chi-square {:.1f} > {:.1f}", l.chi2, options.gate_chi2);
      }
      progress.Tick();
    }
  });
  progress.Finish();
  return {std::move(found), std::move(found_points)};
}

// Records a round's verified hypotheses: their pairs as tested, each in the
// table, the accepted ones (with their inlier points, moved out of
// `verified`) as the graph's loops, and the counts in `summary`. Returns the
// number accepted.
int RecordVerified(Verified* verified, std::set<std::pair<int, int>>* tested, std::vector<LoopClosure>* graph_loops,
                   std::map<std::pair<int, int>, std::vector<LoopPoint>>* loop_points, std::vector<LoopClosure>* table,
                   LoopSummary* summary) {
  const std::vector<LoopClosure>& found = verified->found;
  int accepted = 0;
  for (size_t h = 0; h < found.size(); ++h) {
    const LoopClosure& l = found[h];
    tested->insert({l.from, l.to});
    summary->hypotheses += 1;
    if (l.accepted) {
      ++accepted;
      graph_loops->push_back(l);
      (*loop_points)[{l.from, l.to}] = std::move(verified->found_points[h]);
    } else if (std::isfinite(l.chi2)) {
      ++summary->rejected_gate;
    } else {
      ++summary->rejected_matching;
    }
    spdlog::debug("loop {}-{} P={:.2f} matches {} inliers {} spread {:.2f} chi2 {:.1f}: {}", l.from, l.to,
                  l.probability, l.matches, l.inliers, l.spread, l.chi2, l.accepted ? "accepted" : l.reason);
    table->push_back(l);
  }
  summary->accepted += accepted;
  return accepted;
}

// The accepted loops' points as two-observation tracks, numbered in the
// table's order from 0; `count` is the number of tracks.
std::vector<TrackObservation> LoopTracks(const std::vector<LoopClosure>& table,
                                         const std::map<std::pair<int, int>, std::vector<LoopPoint>>& loop_points,
                                         int64_t* count) {
  std::vector<TrackObservation> tracks;
  int64_t track = 0;
  for (const LoopClosure& l : table) {
    if (!l.accepted) continue;
    for (const LoopPoint& p : loop_points.at({l.from, l.to})) {
      tracks.push_back({track, l.from, p.from[0], p.from[1], p.from[2], p.from[3]});
      tracks.push_back({track, l.to, p.to[0], p.to[1], p.to[2], p.to[3]});
      ++track;
    }
  }
  *count = track;
  return tracks;
}

}  // namespace

LoopSummary RunLoops(const LoopOptions& options, const Workspace& workspace) {
  const Timer timer = StartStage("loops", options);
  const IngestFiles ingest = workspace.Ingest();
  const MissionGraphInput base = LoadMissionGraphInput(workspace, false, false);
  const std::vector<ImagePair>& pairs = base.pairs;
  const int n = static_cast<int>(pairs.size());
  const bool navigation = base.priors.front().has_prior;
  cv::setNumThreads(options.threads);

  // Seafloor depth under each pair: the vehicle's depth plus its altitude
  // (the median altitude where a pair has none).
  std::vector<double> altitudes;
  for (const PosePrior& p : base.priors) {
    if (std::isfinite(p.altitude_m) && p.altitude_m > 0) altitudes.push_back(p.altitude_m);
  }
  LoopSummary summary;
  std::vector<LoopClosure> table;
  const bool footprints = options.footprint_candidates && navigation && !altitudes.empty();
  const bool by_appearance = options.appearance == "always" || (options.appearance == "auto" && !footprints);
  if (!footprints) {
    if (options.footprint_candidates) {
      spdlog::warn("loops: {}: no footprint hypotheses without navigation and altitude{}", ingest.PosePriors().string(),
                   by_appearance ? "; candidates from appearance" : "");
    }
  }
  std::nth_element(altitudes.begin(), altitudes.begin() + altitudes.size() / 2, altitudes.end());
  FootprintModel model;
  model.median_altitude = altitudes.empty() ? NAN : altitudes[altitudes.size() / 2];
  model.k = base.rig.left.K();
  model.width = base.rig.left.width;
  model.height = base.rig.left.height;

  Verifier verifier(options, base.rig, pairs);
  std::set<std::pair<int, int>> tested;
  std::map<std::pair<int, int>, std::vector<LoopPoint>> loop_points;  // accepted loops' inlier points
  MissionGraphInput input = base;
  std::vector<Rigid3> estimate;
  std::map<std::pair<int, int>, double> similar;  // appearance candidates and their similarity (round 0)
  if (by_appearance) similar = SimilarPairs(options, n, &verifier, &summary.hypotheses_s);
  for (int round = 0; round < options.max_rounds && (footprints || (by_appearance && round == 0)); ++round) {
    // Optimise with the loops so far; candidates from a spatial index of the
    // footprint centres, within reach of the poses' uncertainty.
    std::vector<FootprintCamera> cams(n);
    const Timer t_optimize;
    auto candidates = [&](const MissionGraphResult& g) {
      std::vector<std::pair<int, int>> out;
      if (round == 0) {
        for (const auto& [pair, score] : similar) out.push_back(pair);
      }
      if (footprints) FootprintCandidates(options, base, model, g, tested, &cams, &out);
      return out;
    };
    // The rounds optimise the graph of edges (the bundle adjustment is the optimize stage's).
    OptimizeOptions graph = options.graph;
    graph.bundle.enabled = false;
    const MissionGraphResult g = OptimizeMissionGraph(graph, input, estimate, candidates, ingest.dir.string());
    estimate = g.world_from_vehicle;
    summary.optimize_s += t_optimize.ElapsedSeconds();
    const Timer t_hypotheses;
    const std::vector<Hypothesis> hypotheses = Hypothesise(options, model, g, cams, footprints, round, similar, tested);
    summary.hypotheses_s += t_hypotheses.ElapsedSeconds();
    spdlog::info("round {}: {} candidate pairs, {} hypotheses (P(overlap >= {:.0f} %) >= {:.2f}, or similar in appearance)",
                 round, g.cross_pairs.size(), hypotheses.size(), 100 * options.min_overlap, options.min_probability);
    if (hypotheses.empty()) break;
    ++summary.rounds;

    const Timer t_verify;
    Verified verified = VerifyHypotheses(options, base, g, hypotheses, round, &verifier);
    summary.verification_s += t_verify.ElapsedSeconds();
    const int accepted = RecordVerified(&verified, &tested, &input.loops, &loop_points, &table, &summary);
    spdlog::info("round {}: {} of {} hypotheses accepted ({:.1f} s; {} pairs' features cached)", round, accepted,
                 verified.found.size(), t_verify.ElapsedSeconds(), verifier.cached());
    if (accepted == 0) break;
  }
  std::sort(table.begin(), table.end(),
            [](const LoopClosure& a, const LoopClosure& b) { return std::make_pair(a.from, a.to) < std::make_pair(b.from, b.to); });

  workspace.CreateDirectories();
  const LoopsFiles files = workspace.Loops();
  StagingDir staging(files.dir);
  AtomicFile product(workspace.Products().Loops());
  WriteLoopClosures(table, product.temp_path().string());
  int64_t track = 0;
  const std::vector<TrackObservation> tracks = LoopTracks(table, loop_points, &track);
  WriteFeatureTracks(tracks, LoopsFiles{staging.path()}.Tracks().string());
  StageManifest manifest("loops", workspace.LoopsInputs(), workspace.LoopsOutputs(),
                         LoopOptions::Table().Values(options));
  manifest.summary = {{"pairs", n},
                      {"rounds", summary.rounds},
                      {"hypotheses", summary.hypotheses},
                      {"accepted", summary.accepted},
                      {"rejected_matching", summary.rejected_matching},
                      {"rejected_gate", summary.rejected_gate},
                      {"optimize_s", summary.optimize_s},
                      {"hypotheses_s", summary.hypotheses_s},
                      {"verification_s", summary.verification_s},
                      {"track_points", track},
                      {"loops_format_version", kLoopsFormatVersion}};
  manifest.wall_time_s = timer.ElapsedSeconds();
  WriteStageManifest(manifest, LoopsFiles{staging.path()}.Manifest());
  staging.Commit();
  product.Commit();
  spdlog::info("{} hypotheses in {} rounds: {} accepted, {} rejected by matching, {} by the chi-square gate ({:.1f} s)",
               summary.hypotheses, summary.rounds, summary.accepted, summary.rejected_matching, summary.rejected_gate,
               timer.ElapsedSeconds());
  return summary;
}

}  // namespace seamap
