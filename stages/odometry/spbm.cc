#include "spbm.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "seamap/geometry/rotation.h"

namespace seamap::odometry {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The correspondence's covariance of p_from - (R p_to + t).
std::vector<int> Consistent(const std::vector<Correspondence>& c, const Eigen::Matrix3d& r, const Eigen::Vector3d& t,
                            double gate) {
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(c.size()); ++i) {
    if (RegistrationMahalanobis2(c[static_cast<size_t>(i)], r, t) <= gate) out.push_back(i);
  }
  return out;
}

// The inliers' disparities in the `to` pair, and their median in `median`.
std::vector<double> InlierDisparities(const std::vector<Correspondence>& c, const std::vector<int>& inliers,
                                      double* median) {
  std::vector<double> disparity;
  for (int i : inliers) disparity.push_back(c[i].obs_to.x() - c[i].obs_to.z());
  std::vector<double> sorted = disparity;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  *median = sorted[sorted.size() / 2];
  return disparity;
}

// The rotation from the far features (at or below the median disparity):
// their bearings, aligned by SVD.
Eigen::Matrix3d FarRotation(const std::vector<Correspondence>& c, const std::vector<int>& inliers,
                            const std::vector<double>& disparity, double median) {
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < inliers.size(); ++k) {
    if (disparity[k] > median) continue;
    const Correspondence& m = c[inliers[k]];
    cross += m.p_from.normalized() * m.p_to.normalized().transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// The translation from the near features (at or above the median disparity)
// under the rotation `r`: the mean of their back-mapped offsets, weighted by
// their inverse covariance.
Eigen::Vector3d NearTranslation(const std::vector<Correspondence>& c, const std::vector<int>& inliers,
                                const std::vector<double>& disparity, double median, const Eigen::Matrix3d& r) {
  Eigen::Matrix3d w_sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d wt_sum = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < inliers.size(); ++k) {
    if (disparity[k] < median) continue;
    const Correspondence& m = c[inliers[k]];
    const Eigen::Matrix3d w = RegistrationCovariance(m, r).inverse();
    w_sum += w;
    wt_sum += w * (m.p_from - r * m.p_to);
  }
  return w_sum.ldlt().solve(wt_sum);
}

// The edge's covariance (`out`'s covariance and variance factor) from the
// inlier features alone (the prediction is the navigation's or the previous
// edge's, not a new measurement), scaled by the variance factor when above 1;
// false when the information matrix is singular.
bool FeatureCovariance(const std::vector<Correspondence>& c, const std::vector<int>& inliers, const Eigen::Matrix3d& r,
                       const Eigen::Vector3d& t, MotionEstimate* out) {
  Matrix6d information = Matrix6d::Zero();
  double chi2 = 0;
  for (int i : inliers) {
    const Correspondence& m = c[i];
    Eigen::Matrix<double, 3, 6> j;
    j << Skew(r * m.p_to), -Eigen::Matrix3d::Identity();
    information += j.transpose() * RegistrationCovariance(m, r).inverse() * j;
    chi2 += RegistrationMahalanobis2(m, r, t);
  }
  const Eigen::LDLT<Matrix6d> ldlt(information);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return false;
  out->covariance = ldlt.solve(Matrix6d::Identity());
  out->covariance = 0.5 * (out->covariance + out->covariance.transpose());
  const int dof = 3 * static_cast<int>(inliers.size()) - 6;
  out->variance_factor = dof > 0 ? chi2 / dof : 1.0;
  if (out->variance_factor > 1.0) out->covariance *= out->variance_factor;
  return true;
}

}  // namespace

Spbm::Spbm(const RectifiedCamera& camera, double sigma_px, const SpbmOptions& options)
    : camera_(camera), sigma_px_(sigma_px), options_(options) {}

void Spbm::Triangulate(const Eigen::Vector2d& left, double disparity, double variance, Eigen::Vector3d* point,
                       Eigen::Matrix3d* covariance) const {
  const double b = camera_.baseline_m, z = camera_.fx * b / disparity;
  const double x = (left.x() - camera_.cx) * z / camera_.fx, y = (left.y() - camera_.cy) * z / camera_.fy;
  *point = {x, y, z};
  Eigen::Matrix3d j;  // d(x, y, z) / d(u, v, disparity)
  j << z / camera_.fx, 0, -x / disparity, 0, z / camera_.fy, -y / disparity, 0, 0, -z / disparity;
  const Eigen::Vector3d s(sigma_px_ * sigma_px_, sigma_px_ * sigma_px_, variance);
  *covariance = j * s.asDiagonal() * j.transpose();
}

void Spbm::Reset() {
  smoothed_.clear();
  has_velocity_ = false;
}

void Spbm::TriangulateSmoothed(const std::vector<int64_t>& tracks, std::vector<Correspondence>* c) const {
  for (size_t k = 0; k < c->size(); ++k) {
    const auto it = smoothed_.find(tracks[k]);
    if (it == smoothed_.end()) continue;
    Correspondence& m = (*c)[k];
    Triangulate(m.obs_from.head<2>(), it->second.disparity_px, it->second.variance_px2, &m.p_from, &m.c_from);
  }
}

Spbm::Prediction Spbm::Predict(const Rigid3* prior, const Matrix6d* prior_covariance) const {
  Prediction out;
  if (prior != nullptr && prior_covariance != nullptr) {
    out.valid = true;
    out.r = prior->RotationMatrix();
    out.t = prior->translation;
    out.covariance = *prior_covariance;
  } else if (has_velocity_) {
    out.valid = true;
    out.r = velocity_.RotationMatrix();
    out.t = velocity_.translation;
    Matrix6d q = Matrix6d::Zero();
    q.diagonal() << Eigen::Vector3d::Constant(options_.velocity_sigma_rad * options_.velocity_sigma_rad),
        Eigen::Vector3d::Constant(options_.velocity_sigma_m * options_.velocity_sigma_m);
    out.covariance = velocity_covariance_ + q;
  }
  return out;
}

// The features the prediction explains (at a wide gate); when that is too few
// (no or a bad prediction), the best 3-point registration's.
std::vector<int> Spbm::FirstInliers(const std::vector<Correspondence>& c, const Prediction& prediction,
                                    std::mt19937* rng, Eigen::Matrix3d* r, Eigen::Vector3d* t) const {
  const int n = static_cast<int>(c.size());
  const double wide_gate = std::max(options_.inlier_chi2, 16.27);
  *r = prediction.r;
  *t = prediction.t;
  std::vector<int> inliers;
  if (prediction.valid) inliers = Consistent(c, *r, *t, wide_gate);
  if (static_cast<int>(inliers.size()) < std::max(options_.min_inliers, n / 3)) {
    Consensus consensus = RansacRegistration(c, wide_gate, options_.ransac_iterations, rng);
    if (!consensus.inliers.empty()) {
      *r = consensus.motion.RotationMatrix();
      *t = consensus.motion.translation;
    }
    inliers = std::move(consensus.inliers);
  }
  return inliers;
}

// Gauss-Newton on every inlier's Mahalanobis registration error plus the prediction.
void Spbm::IteratedUpdate(const std::vector<Correspondence>& c, const std::vector<int>& inliers,
                          const Prediction& prediction, const Matrix6d& p_minus_inverse, Eigen::Matrix3d* r,
                          Eigen::Vector3d* t) const {
  for (int it = 0; it < options_.iterations; ++it) {
    Matrix6d h = p_minus_inverse;
    Vector6d g = Vector6d::Zero();
    if (prediction.valid) {
      Vector6d dx;
      dx << RotationVector(Eigen::Matrix3d(*r * prediction.r.transpose())), *t - prediction.t;
      g = p_minus_inverse * dx;
    }
    Matrix6d information = Matrix6d::Zero();
    for (int i : inliers) {
      const Correspondence& m = c[i];
      const Eigen::Vector3d rp = *r * m.p_to;
      const Eigen::Vector3d e = m.p_from - (rp + *t);
      Eigen::Matrix<double, 3, 6> j;
      j << Skew(rp), -Eigen::Matrix3d::Identity();
      const Eigen::Matrix3d w = RegistrationCovariance(m, *r).inverse();
      information += j.transpose() * w * j;
      g += j.transpose() * w * e;
    }
    h += information;
    const Vector6d step = -h.ldlt().solve(g);
    *r = RotationFromVector(step.head<3>()) * *r;
    *t += step.tail<3>();
    if (step.norm() < 1e-10) break;
  }
}

// The previous (smoothed) point moved by the motion predicts this pair's
// disparity, fused with the measured one; the prediction's variance is
// inflated so that about smoothing_pairs pairs count (fading memory).
void Spbm::SmoothDisparities(const std::vector<Correspondence>& c, const std::vector<int64_t>& tracks,
                             const std::vector<int>& inliers, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  const int n = static_cast<int>(c.size());
  std::unordered_map<int64_t, Smoothed> next;
  const double fade = options_.smoothing_pairs > 1
                          ? static_cast<double>(options_.smoothing_pairs) / (options_.smoothing_pairs - 1)
                          : 1e12;
  const double measured_variance = 2 * sigma_px_ * sigma_px_;
  std::vector<bool> consistent(static_cast<size_t>(n), false);
  for (int i : inliers) consistent[static_cast<size_t>(i)] = true;
  for (int k = 0; k < n; ++k) {
    const Correspondence& m = c[static_cast<size_t>(k)];
    Smoothed s{m.obs_to.x() - m.obs_to.z(), measured_variance};
    const auto it = smoothed_.find(tracks[static_cast<size_t>(k)]);
    const double previous_d = it != smoothed_.end() ? it->second.disparity_px : m.obs_from.x() - m.obs_from.z();
    const double previous_v = it != smoothed_.end() ? it->second.variance_px2 : measured_variance;
    const Eigen::Vector3d moved = r.transpose() * (m.p_from - t);
    if (consistent[static_cast<size_t>(k)] && moved.z() > 0 && previous_d > 0) {
      const double predicted = camera_.fx * camera_.baseline_m / moved.z();
      const double ratio = predicted / previous_d;
      const double a = 1.0 / (fade * previous_v * ratio * ratio), b = 1.0 / measured_variance;
      s.variance_px2 = 1.0 / (a + b);
      s.disparity_px = s.variance_px2 * (a * predicted + b * s.disparity_px);
    }
    next[tracks[static_cast<size_t>(k)]] = s;
  }
  smoothed_ = std::move(next);
}

MotionEstimate Spbm::Estimate(std::vector<Correspondence> c, const std::vector<int64_t>& tracks, const Rigid3* prior,
                              const Matrix6d* prior_covariance, std::mt19937* rng) {
  MotionEstimate out;
  const int n = static_cast<int>(c.size());
  TriangulateSmoothed(tracks, &c);
  if (n < std::max(3, options_.min_inliers)) {
    out.reason = fmt::format("too few matches ({} < {})", n, std::max(3, options_.min_inliers));
    Reset();
    return out;
  }
  const Prediction prediction = Predict(prior, prior_covariance);
  // Motion consistency, first pass: the features the prediction explains,
  // else the best 3-point registration's.
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  std::vector<int> inliers = FirstInliers(c, prediction, rng, &r, &t);

  const Matrix6d p_minus_inverse = prediction.valid ? Matrix6d(prediction.covariance.inverse()) : Matrix6d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    if (static_cast<int>(inliers.size()) < options_.min_inliers) break;
    double median = 0;
    const std::vector<double> disparity = InlierDisparities(c, inliers, &median);
    r = FarRotation(c, inliers, disparity, median);
    t = NearTranslation(c, inliers, disparity, median, r);
    // The iterated EKF update from there.
    IteratedUpdate(c, inliers, prediction, p_minus_inverse, &r, &t);
    inliers = Consistent(c, r, t, options_.inlier_chi2);
  }
  if (static_cast<int>(inliers.size()) < options_.min_inliers) {
    out.reason = fmt::format("too few consistent features ({} of {} matches < {})", inliers.size(), n,
                             options_.min_inliers);
    Reset();
    return out;
  }
  if (inliers.size() < options_.min_inlier_fraction * n) {
    out.reason = fmt::format("consistent features are {} of {} matches (below {:.0f} %): no reliable consensus",
                             inliers.size(), n, 100 * options_.min_inlier_fraction);
    Reset();
    return out;
  }
  if (!FeatureCovariance(c, inliers, r, t, &out)) {
    out.reason = "degenerate geometry (singular information matrix)";
    Reset();
    return out;
  }
  out.to_in_from = Rigid3(r, t);
  out.inliers = static_cast<int>(inliers.size());
  out.inlier_index = inliers;
  out.ok = true;

  // The EKF's state for the next pair, and the tracks' disparities smoothed.
  has_velocity_ = true;
  velocity_ = out.to_in_from;
  velocity_covariance_ = out.covariance;
  SmoothDisparities(c, tracks, inliers, r, t);
  return out;
}

}  // namespace seamap::odometry
