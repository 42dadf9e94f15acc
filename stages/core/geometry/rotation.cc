#include "seamap/geometry/rotation.h"

#include <cmath>
#include <algorithm>

namespace seamap {

Eigen::Matrix3d RotationFromRollPitchHeading(double roll_rad, double pitch_rad, double heading_rad) {
  return (Eigen::AngleAxisd(heading_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Matrix3d RotationFromRollPitchHeading(const Eigen::Vector3d& rpy_rad) {
  return RotationFromRollPitchHeading(rpy_rad.x(), rpy_rad.y(), rpy_rad.z());
}

Eigen::Vector3d RollPitchHeadingFromRotation(const Eigen::Matrix3d& r) {
  // R = Rz(h) Ry(p) Rx(r): r20 = -sin(p), r21 = cos(p) sin(r), r22 = cos(p) cos(r),
  // r10 = sin(h) cos(p), r00 = cos(h) cos(p).
  const double sp = std::clamp(-r(2, 0), -1.0, 1.0);
  const double pitch = std::asin(sp);
  if (std::abs(sp) > 1.0 - 1e-12) {
    // Gimbal lock: only heading - sign * roll is observable; put it all in heading.
    const double heading = std::atan2(-r(0, 1), r(1, 1));
    return {0.0, pitch, WrapAngle(heading)};
  }
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

Eigen::Matrix3d RotationFromXyzEuler(const Eigen::Vector3d& xyz_rad) {
  return (Eigen::AngleAxisd(xyz_rad.x(), Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(xyz_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(xyz_rad.z(), Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

Eigen::Vector3d XyzEulerFromRotation(const Eigen::Matrix3d& r) {
  // R = Rx(a) Ry(b) Rz(c): r02 = sin(b), r12 = -sin(a) cos(b), r22 = cos(a) cos(b),
  // r01 = -cos(b) sin(c), r00 = cos(b) cos(c).
  const double sb = std::clamp(r(0, 2), -1.0, 1.0);
  const double b = std::asin(sb);
  if (std::abs(sb) > 1.0 - 1e-12) {
    return {0.0, b, WrapAngle(std::atan2(r(1, 0), r(1, 1)))};
  }
  return {std::atan2(-r(1, 2), r(2, 2)), b, std::atan2(-r(0, 1), r(0, 0))};
}

double WrapAngle(double angle_rad) {
  double a = std::fmod(angle_rad + M_PI, 2.0 * M_PI);
  if (a <= 0) a += 2.0 * M_PI;
  return a - M_PI;
}

Eigen::Vector3d RotationVector(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd a(rotation);
  return a.axis() * a.angle();
}

Eigen::Vector3d RotationVector(const Eigen::Quaterniond& rotation) {
  const Eigen::AngleAxisd a(rotation);
  return a.axis() * a.angle();
}

Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix();
}

Eigen::Matrix3d WorldRotationFromEulerRates(const Eigen::Vector3d& rpy) {
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
  Eigen::Matrix3d a;
  a << rz * ry * Eigen::Vector3d::UnitX(), rz * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ();
  return a;
}

}  // namespace seamap
