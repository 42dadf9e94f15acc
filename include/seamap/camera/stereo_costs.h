// Ceres pieces of the stereo motion estimate: a rotation manifold whose
// tangent is the left rotation vector (R + r = Exp(r) R), the maximum-
// likelihood 3D registration residual and the rectified stereo reprojection
// residual. Quaternions are stored [w, x, y, z] (ceres/rotation.h order).
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/rotation.h>

#include <string>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

// x + r = quaternion(Exp(r)) * x; y - x = Log(y * x^-1).
struct LeftRotationPlus {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* x_plus_delta) const {
    T q[4];
    ceres::AngleAxisToQuaternion(delta, q);
    ceres::QuaternionProduct(q, x, x_plus_delta);
    return true;
  }
  template <typename T>
  bool Minus(const T* y, const T* x, T* y_minus_x) const {
    const T x_inverse[4] = {x[0], -x[1], -x[2], -x[3]};
    T q[4];
    ceres::QuaternionProduct(y, x_inverse, q);
    ceres::QuaternionToAngleAxis(q, y_minus_x);
    return true;
  }
};
using LeftRotationManifold = ceres::AutoDiffManifold<LeftRotationPlus, 4, 3>;

// A motion to refine: Ceres' two parameter blocks q [w, x, y, z] (on the
// LeftRotationManifold) and t, in a problem that owns its manifolds.
struct MotionProblem {
  MotionProblem(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : q{rotation.w(), rotation.x(), rotation.y(), rotation.z()},
        t{translation.x(), translation.y(), translation.z()},
        problem(OwningManifolds()) {
    problem.AddParameterBlock(q, 4, new LeftRotationManifold);
    problem.AddParameterBlock(t, 3);
  }
  MotionProblem(const MotionProblem&) = delete;
  MotionProblem& operator=(const MotionProblem&) = delete;
  Rigid3 Motion() const { return Rigid3(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2])); }
  static ceres::Problem::Options OwningManifolds() {
    ceres::Problem::Options options;
    options.manifold_ownership = ceres::TAKE_OWNERSHIP;
    return options;
  }

  double q[4];
  double t[3];
  ceres::Problem problem;
};

// Mahon's ML 3D registration, with the point covariances evaluated at the
// current estimate: W (p_from - (R p_to + t)), W the inverse Cholesky factor
// of C_from + R C_to R^T. Parameters: q (4), t (3); residual 3 (sigmas).
struct Registration3dCost {
  Registration3dCost(const Eigen::Vector3d& p_from, const Eigen::Vector3d& p_to, const Eigen::Matrix3d& whitening)
      : p_from_(p_from), p_to_(p_to), w_(whitening) {}
  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    const T p[3] = {T(p_to_.x()), T(p_to_.y()), T(p_to_.z())};
    T rp[3];
    ceres::QuaternionRotatePoint(q, p, rp);
    const Eigen::Matrix<T, 3, 1> e(T(p_from_.x()) - rp[0] - t[0], T(p_from_.y()) - rp[1] - t[1],
                                   T(p_from_.z()) - rp[2] - t[2]);
    const Eigen::Matrix<T, 3, 1> r = w_.cast<T>() * e;
    residual[0] = r[0];
    residual[1] = r[1];
    residual[2] = r[2];
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& p_from, const Eigen::Vector3d& p_to,
                                     const Eigen::Matrix3d& whitening) {
    return new ceres::AutoDiffCostFunction<Registration3dCost, 3, 4, 3>(new Registration3dCost(p_from, p_to, whitening));
  }
  Eigen::Vector3d p_from_, p_to_;
  Eigen::Matrix3d w_;
};

// A rectified stereo observation (u_left, v, u_right) of a point: fx, fy, cx,
// cy and the baseline b of the rectified pair; residuals in units of sigma_px.
// `offset` is the pair's disparity bias (px): the observed right column is
// the ideal one plus the offset, so the true disparity is measured + offset.
struct RectifiedStereo {
  double fx = 1, fy = 1, cx = 0, cy = 0, baseline_m = 1, sigma_px = 1;
  template <typename Camera>  // anything with fx, fy, cx, cy, baseline_m
  static RectifiedStereo Of(const Camera& c, double sigma_px) {
    return {c.fx, c.fy, c.cx, c.cy, c.baseline_m, sigma_px};
  }
  template <typename T>
  bool Residual(const T* x, const T& offset, const Eigen::Vector3d& observed, T* residual) const {
    if (x[2] <= T(1e-6)) return false;
    const T inv_z = T(1.0) / x[2];
    residual[0] = (T(fx) * x[0] * inv_z + T(cx) - T(observed.x())) / T(sigma_px);
    residual[1] = (T(fy) * x[1] * inv_z + T(cy) - T(observed.y())) / T(sigma_px);
    residual[2] = (T(fx) * (x[0] - T(baseline_m)) * inv_z + T(cx) + offset - T(observed.z())) / T(sigma_px);
    return true;
  }
};

// The point (in the `from` frame) seen in the `from` pair. Parameters: X (3), offset (1).
struct StereoFromCost {
  StereoFromCost(const RectifiedStereo& s, const Eigen::Vector3d& observed) : s_(s), observed_(observed) {}
  template <typename T>
  bool operator()(const T* x, const T* offset, T* residual) const {
    return s_.Residual(x, offset[0], observed_, residual);
  }
  static ceres::CostFunction* Create(const RectifiedStereo& s, const Eigen::Vector3d& observed) {
    return new ceres::AutoDiffCostFunction<StereoFromCost, 3, 3, 1>(new StereoFromCost(s, observed));
  }
  RectifiedStereo s_;
  Eigen::Vector3d observed_;
};

// The same point seen in the `to` pair: X_to = R^T (X - t). Parameters: q, t, X, offset.
struct StereoToCost {
  StereoToCost(const RectifiedStereo& s, const Eigen::Vector3d& observed) : s_(s), observed_(observed) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* x, const T* offset, T* residual) const {
    const T q_inverse[4] = {q[0], -q[1], -q[2], -q[3]};
    const T d[3] = {x[0] - t[0], x[1] - t[1], x[2] - t[2]};
    T x_to[3];
    ceres::QuaternionRotatePoint(q_inverse, d, x_to);
    return s_.Residual(x_to, offset[0], observed_, residual);
  }
  static ceres::CostFunction* Create(const RectifiedStereo& s, const Eigen::Vector3d& observed) {
    return new ceres::AutoDiffCostFunction<StereoToCost, 3, 4, 3, 3, 1>(new StereoToCost(s, observed));
  }
  RectifiedStereo s_;
  Eigen::Vector3d observed_;
};

// The robust loss by name (huber, cauchy; none: nullptr), its scale in sigmas.
inline ceres::LossFunction* MakeLoss(const std::string& loss, double scale) {
  if (loss == "huber") return new ceres::HuberLoss(scale);
  if (loss == "cauchy") return new ceres::CauchyLoss(scale);
  return nullptr;
}

// A Gaussian prior on the disparity offset (px): (offset - mean) / sigma.
struct OffsetPrior {
  double mean = 0, sigma = 1;
  template <typename T>
  bool operator()(const T* offset, T* residual) const {
    residual[0] = (offset[0] - T(mean)) / T(sigma);
    return true;
  }
};

}  // namespace seamap
