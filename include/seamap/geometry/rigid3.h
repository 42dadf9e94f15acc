// Rigid transforms between named frames on Eigen. A Rigid3 named `a_from_b`
// maps a point expressed in frame b into frame a: p_a = a_from_b * p_b.
// Compose as a_from_c = a_from_b * b_from_c.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace seamap {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r.normalized()), translation(t) {}
  Rigid3(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(Eigen::Quaterniond(r).normalized()), translation(t) {}

  static Rigid3 Identity() { return Rigid3(); }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;
  Rigid3 Inverse() const;

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const { return rotation * point + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return Rigid3(rotation * other.rotation, rotation * other.translation + translation);
  }
};

// Angle of the rotation that takes `a` to `b` (radians, [0, pi]).
double RotationAngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Spherical interpolation of poses: linear translation, slerp rotation; t in [0, 1].
Rigid3 Interpolate(const Rigid3& a, const Rigid3& b, double t);

}  // namespace seamap
