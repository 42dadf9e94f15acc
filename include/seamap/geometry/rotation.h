// Euler-angle conventions used by navigation systems and by the ACFR format.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace seamap {

// Vehicle attitude, body to NED: R = Rz(heading) * Ry(pitch) * Rx(roll) (ZYX).
Eigen::Matrix3d RotationFromRollPitchHeading(double roll_rad, double pitch_rad, double heading_rad);
Eigen::Matrix3d RotationFromRollPitchHeading(const Eigen::Vector3d& rpy_rad);

// Inverse of RotationFromRollPitchHeading: (roll, pitch, heading) with roll and
// heading in (-pi, pi], pitch in [-pi/2, pi/2]. At pitch = +-pi/2 (gimbal lock)
// roll is set to 0 and heading absorbs the rest.
Eigen::Vector3d RollPitchHeadingFromRotation(const Eigen::Matrix3d& rotation);

// ACFR stereo_pose_est.data angles: rotations about X, then the new Y, then the
// new Z that align the NED axes with the camera axes: R = Rx(a) * Ry(b) * Rz(c)
// (world_from_camera).
Eigen::Matrix3d RotationFromXyzEuler(const Eigen::Vector3d& xyz_rad);
Eigen::Vector3d XyzEulerFromRotation(const Eigen::Matrix3d& rotation);

// The world-frame rotation vector of small changes of (roll, pitch, heading)
// at `rpy_rad` (R = Rz(h) Ry(p) Rx(r)): dtheta = A d(rpy), A's columns the
// rotated x axis, the once-rotated y axis and z.
Eigen::Matrix3d WorldRotationFromEulerRates(const Eigen::Vector3d& rpy_rad);

// Wraps an angle to (-pi, pi].
double WrapAngle(double angle_rad);

// Rotation vectors (axis times angle, rad): of a rotation (the log map, angle
// in [0, pi]) and back (the exp map).
Eigen::Vector3d RotationVector(const Eigen::Matrix3d& rotation);
Eigen::Vector3d RotationVector(const Eigen::Quaterniond& rotation);
Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& rotation_vector);

// The cross-product matrix: Skew(v) * w = v x w (templated for Ceres Jets).
template <typename T>
Eigen::Matrix<T, 3, 3> Skew(const Eigen::Matrix<T, 3, 1>& v) {
  Eigen::Matrix<T, 3, 3> m;
  m << T(0), -v.z(), v.y(), v.z(), T(0), -v.x(), -v.y(), v.x(), T(0);
  return m;
}
inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) { return Skew<double>(v); }

}  // namespace seamap
