// Internal to the optimize stage: the Ceres cost functors of the mission graph
// (relative poses of left cameras, the navigation's attitude and depth,
// horizontal positions, and the bundle adjustment's stereo observations).
// Pose blocks are [qx qy qz qw tx ty tz] (world_from_vehicle).
#pragma once

#include <cmath>

#include <ceres/autodiff_cost_function.h>
#include <ceres/jet.h>
#include <ceres/rotation.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "seamap/camera/camera.h"
#include "seamap/camera/projection.h"
#include "seamap/geometry/rigid3.h"

namespace seamap::mission {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

inline double ValueOf(double x) { return x; }
template <typename T, int N>
double ValueOf(const ceres::Jet<T, N>& x) {
  return x.a;
}

// Pose block [qx qy qz qw tx ty tz]: world_from_vehicle.
template <typename T>
Eigen::Quaternion<T> QuaternionOf(const T* p) {
  return Eigen::Quaternion<T>(p[3], p[0], p[1], p[2]);
}

template <typename T>
T WrappedDifference(const T& a, double b) {
  T d = a - T(b);
  const double k = std::round(ValueOf(d) / (2 * M_PI));
  return d - T(2 * M_PI * k);
}

// W with W^T W = covariance^-1 (eigenvalues clamped so that a singular
// block cannot make it infinite).
Matrix6d Whitening(const Matrix6d& covariance);

// Relative pose of two left cameras against a measurement: the rotation
// error Log(R R_meas^T) (left perturbation) and the translation error,
// whitened. Vehicle increments use identity mounts.
struct RelativeCost {
  Eigen::Quaterniond mount_i_q, mount_j_q, measured_q;
  Eigen::Vector3d mount_i_t, mount_j_t, measured_t;
  Matrix6d whitening;

  template <typename T>
  bool operator()(const T* pi, const T* pj, T* residual) const {
    const Eigen::Quaternion<T> qi = QuaternionOf(pi), qj = QuaternionOf(pj);
    const Eigen::Matrix<T, 3, 1> ti(pi[4], pi[5], pi[6]), tj(pj[4], pj[5], pj[6]);
    const Eigen::Quaternion<T> qci = qi * mount_i_q.cast<T>(), qcj = qj * mount_j_q.cast<T>();
    const Eigen::Matrix<T, 3, 1> tci = qi * mount_i_t.cast<T>() + ti, tcj = qj * mount_j_t.cast<T>() + tj;
    const Eigen::Quaternion<T> q_rel = qci.conjugate() * qcj;
    const Eigen::Matrix<T, 3, 1> t_rel = qci.conjugate() * (tcj - tci);
    const Eigen::Quaternion<T> dq = q_rel * measured_q.conjugate().cast<T>();
    const T dq_wxyz[4] = {dq.w(), dq.x(), dq.y(), dq.z()};
    Eigen::Matrix<T, 6, 1> e;
    ceres::QuaternionToAngleAxis(dq_wxyz, e.data());
    e.template tail<3>() = t_rel - measured_t.cast<T>();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = whitening.cast<T>() * e;
    return true;
  }

  static ceres::CostFunction* Create(const Rigid3& mount_i, const Rigid3& mount_j, const Rigid3& measured,
                                     const Matrix6d& covariance) {
    return new ceres::AutoDiffCostFunction<RelativeCost, 6, 7, 7>(
        new RelativeCost{mount_i.rotation, mount_j.rotation, measured.rotation, mount_i.translation,
                         mount_j.translation, measured.translation, Whitening(covariance)});
  }
};

// Depth, roll, pitch and heading of the vehicle (R = Rz(h) Ry(p) Rx(r)).
// The compass's errors are correlated over the survey: the measured heading
// is the vehicle's plus a bias shared by every pair (its own parameter
// block, with a prior), plus white noise of sigma_heading.
struct AttitudeDepthCost {
  double depth_m, roll, pitch, heading;
  double sigma_depth, sigma_roll, sigma_pitch, sigma_heading;

  template <typename T>
  bool operator()(const T* p, const T* heading_bias, T* residual) const {
    const Eigen::Matrix<T, 3, 3> r = QuaternionOf(p).toRotationMatrix();
    const T s = r(2, 0) < T(-1) ? T(1) : (r(2, 0) > T(1) ? T(-1) : -r(2, 0));
    residual[0] = (p[6] - T(depth_m)) / T(sigma_depth);
    residual[1] = WrappedDifference(ceres::atan2(r(2, 1), r(2, 2)), roll) / T(sigma_roll);
    residual[2] = (ceres::asin(s) - T(pitch)) / T(sigma_pitch);
    residual[3] = WrappedDifference(ceres::atan2(r(1, 0), r(0, 0)) + heading_bias[0], heading) / T(sigma_heading);
    return true;
  }
};

// A zero-mean Gaussian prior on a scalar parameter.
struct ScalarPriorCost {
  double sigma;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    residual[0] = x[0] / T(sigma);
    return true;
  }
};

// A horizontal position: the vehicle's (north, east) plus an offset (where
// the vehicle was at the fix's time relative to the pair's) against a
// measurement, whitened by a 2x2 factor.
struct HorizontalCost {
  Eigen::Vector2d measured, offset;
  Eigen::Matrix2d whitening;

  template <typename T>
  bool operator()(const T* p, T* residual) const {
    const Eigen::Matrix<T, 2, 1> e(p[4] + T(offset.x()) - T(measured.x()), p[5] + T(offset.y()) - T(measured.y()));
    Eigen::Map<Eigen::Matrix<T, 2, 1>> r(residual);
    r = whitening.cast<T>() * e;
    return true;
  }
};

// A track's stereo observation (raw left and right pixels) of its world
// point from pair k's vehicle pose, through the fixed mount and rig.
struct StereoTrackCost {
  PinholeCamera left, right;
  Eigen::Quaterniond right_from_left_q, mount_q;
  Eigen::Vector3d right_from_left_t, mount_t;
  Eigen::Vector4d observed;  // u_left, v_left, u_right, v_right
  double sigma;

  // The rig fixed.
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    return Residual<T>(pose, point, right_from_left_q.cast<T>(), right_from_left_t.cast<T>(), residual);
  }
  // The rig refined: its rotation (x y z w) and translation as parameters.
  template <typename T>
  bool operator()(const T* pose, const T* point, const T* rig_q, const T* rig_t, T* residual) const {
    return Residual<T>(pose, point, QuaternionOf(rig_q), Eigen::Matrix<T, 3, 1>(rig_t[0], rig_t[1], rig_t[2]), residual);
  }

  template <typename T>
  bool Residual(const T* pose, const T* point, const Eigen::Quaternion<T>& rig_q, const Eigen::Matrix<T, 3, 1>& rig_t,
                T* residual) const {
    const Eigen::Quaternion<T> q = QuaternionOf(pose);
    const Eigen::Matrix<T, 3, 1> t(pose[4], pose[5], pose[6]), x(point[0], point[1], point[2]);
    const Eigen::Matrix<T, 3, 1> pv = q.conjugate() * (x - t);
    const Eigen::Matrix<T, 3, 1> pl = mount_q.conjugate().cast<T>() * (pv - mount_t.cast<T>());
    const Eigen::Matrix<T, 3, 1> pr = rig_q * pl + rig_t;
    if (pl.z() <= T(1e-6) || pr.z() <= T(1e-6)) return false;
    T ul, vl, ur, vr;
    DistortAndScale(left.fx, left.fy, left.cx, left.cy, left.distortion, pl.x() / pl.z(), pl.y() / pl.z(), &ul, &vl);
    DistortAndScale(right.fx, right.fy, right.cx, right.cy, right.distortion, pr.x() / pr.z(), pr.y() / pr.z(), &ur, &vr);
    residual[0] = (ul - T(observed[0])) / T(sigma);
    residual[1] = (vl - T(observed[1])) / T(sigma);
    residual[2] = (ur - T(observed[2])) / T(sigma);
    residual[3] = (vr - T(observed[3])) / T(sigma);
    return true;
  }
};

}  // namespace seamap::mission
