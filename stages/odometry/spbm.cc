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

MotionEstimate Spbm::Estimate(std::vector<Correspondence> c, const std::vector<int64_t>& tracks, const Rigid3* prior,
                              const Matrix6d* prior_covariance, std::mt19937* rng) {
  MotionEstimate out;
  const int n = static_cast<int>(c.size());
  // The continuing tracks are triangulated at their smoothed disparities.
  for (int k = 0; k < n; ++k) {
    const auto it = smoothed_.find(tracks[static_cast<size_t>(k)]);
    if (it == smoothed_.end()) continue;
    Correspondence& m = c[static_cast<size_t>(k)];
    Triangulate(m.obs_from.head<2>(), it->second.disparity_px, it->second.variance_px2, &m.p_from, &m.c_from);
  }
  if (n < std::max(3, options_.min_inliers)) {
    out.reason = fmt::format("too few matches ({} < {})", n, std::max(3, options_.min_inliers));
    Reset();
    return out;
  }
  // The EKF's prediction: the navigation's motion, else constant velocity.
  bool predicted = false;
  Eigen::Matrix3d r_minus = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_minus = Eigen::Vector3d::Zero();
  Matrix6d p_minus = Matrix6d::Identity();
  if (prior != nullptr && prior_covariance != nullptr) {
    predicted = true;
    r_minus = prior->RotationMatrix();
    t_minus = prior->translation;
    p_minus = *prior_covariance;
  } else if (has_velocity_) {
    predicted = true;
    r_minus = velocity_.RotationMatrix();
    t_minus = velocity_.translation;
    Matrix6d q = Matrix6d::Zero();
    q.diagonal() << Eigen::Vector3d::Constant(options_.velocity_sigma_rad * options_.velocity_sigma_rad),
        Eigen::Vector3d::Constant(options_.velocity_sigma_m * options_.velocity_sigma_m);
    p_minus = velocity_covariance_ + q;
  }

  // Motion consistency, first pass: the features the prediction explains
  // (at a wide gate); when that is too few (no or a bad prediction), the best
  // 3-point registration's.
  const double wide_gate = std::max(options_.inlier_chi2, 16.27);
  Eigen::Matrix3d r = r_minus;
  Eigen::Vector3d t = t_minus;
  std::vector<int> inliers;
  if (predicted) inliers = Consistent(c, r, t, wide_gate);
  if (static_cast<int>(inliers.size()) < std::max(options_.min_inliers, n / 3)) {
    Consensus consensus = RansacRegistration(c, wide_gate, options_.ransac_iterations, rng);
    if (!consensus.inliers.empty()) {
      r = consensus.motion.RotationMatrix();
      t = consensus.motion.translation;
    }
    inliers = std::move(consensus.inliers);
  }

  const Matrix6d p_minus_inverse = predicted ? Matrix6d(p_minus.inverse()) : Matrix6d::Zero();
  Matrix6d information = Matrix6d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    if (static_cast<int>(inliers.size()) < options_.min_inliers) break;
    // Far features (below the median disparity) for the rotation: their
    // bearings, aligned by SVD.
    std::vector<double> disparity;
    for (int i : inliers) disparity.push_back(c[i].obs_to.x() - c[i].obs_to.z());
    std::vector<double> sorted = disparity;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < inliers.size(); ++k) {
      if (disparity[k] > median) continue;
      const Correspondence& m = c[inliers[k]];
      cross += m.p_from.normalized() * m.p_to.normalized().transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    r = svd.matrixU() * d * svd.matrixV().transpose();
    // Near features (at or above the median) for the translation: the mean
    // of their back-mapped offsets, weighted by their inverse covariance.
    Eigen::Matrix3d w_sum = Eigen::Matrix3d::Zero();
    Eigen::Vector3d wt_sum = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < inliers.size(); ++k) {
      if (disparity[k] < median) continue;
      const Correspondence& m = c[inliers[k]];
      const Eigen::Matrix3d w = RegistrationCovariance(m, r).inverse();
      w_sum += w;
      wt_sum += w * (m.p_from - r * m.p_to);
    }
    t = w_sum.ldlt().solve(wt_sum);
    // The iterated EKF update from there: Gauss-Newton on every inlier's
    // Mahalanobis registration error plus the prediction.
    for (int it = 0; it < options_.iterations; ++it) {
      Matrix6d h = p_minus_inverse;
      Vector6d g = Vector6d::Zero();
      if (predicted) {
        Vector6d dx;
        dx << RotationVector(Eigen::Matrix3d(r * r_minus.transpose())), t - t_minus;
        g = p_minus_inverse * dx;
      }
      information.setZero();
      for (int i : inliers) {
        const Correspondence& m = c[i];
        const Eigen::Vector3d rp = r * m.p_to;
        const Eigen::Vector3d e = m.p_from - (rp + t);
        Eigen::Matrix<double, 3, 6> j;
        j << Skew(rp), -Eigen::Matrix3d::Identity();
        const Eigen::Matrix3d w = RegistrationCovariance(m, r).inverse();
        information += j.transpose() * w * j;
        g += j.transpose() * w * e;
      }
      h += information;
      const Vector6d step = -h.ldlt().solve(g);
      r = RotationFromVector(step.head<3>()) * r;
      t += step.tail<3>();
      if (step.norm() < 1e-10) break;
    }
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
  // The edge's covariance from the features alone (the prediction is the
  // navigation's or the previous edge's, not a new measurement), scaled by the
  // variance factor when above 1.
  information.setZero();
  double chi2 = 0;
  for (int i : inliers) {
    const Correspondence& m = c[i];
    Eigen::Matrix<double, 3, 6> j;
    j << Skew(r * m.p_to), -Eigen::Matrix3d::Identity();
    information += j.transpose() * RegistrationCovariance(m, r).inverse() * j;
    chi2 += RegistrationMahalanobis2(m, r, t);
  }
  const Eigen::LDLT<Matrix6d> ldlt(information);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) {
    out.reason = "degenerate geometry (singular information matrix)";
    Reset();
    return out;
  }
  out.covariance = ldlt.solve(Matrix6d::Identity());
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  const int dof = 3 * static_cast<int>(inliers.size()) - 6;
  out.variance_factor = dof > 0 ? chi2 / dof : 1.0;
  if (out.variance_factor > 1.0) out.covariance *= out.variance_factor;
  out.to_in_from = Rigid3(r, t);
  out.inliers = static_cast<int>(inliers.size());
  out.inlier_index = inliers;
  out.ok = true;

  // The EKF's state for the next pair, and the tracks' disparities smoothed:
  // the previous (smoothed) point moved by the motion predicts this pair's
  // disparity, fused with the measured one; the prediction's variance is
  // inflated so that about smoothing_pairs pairs count (fading memory).
  has_velocity_ = true;
  velocity_ = out.to_in_from;
  velocity_covariance_ = out.covariance;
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
  return out;
}

}  // namespace seamap::odometry
