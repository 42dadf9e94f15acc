#include <gtest/gtest.h>

#include <random>

#include "seamap/geometry/rigid3.h"
#include "seamap/geometry/rotation.h"

namespace seamap {
namespace {

TEST(Rotation, RollPitchHeadingIsZyxBodyToNed) {
  // Heading 90 deg: the body x axis (forward) points east.
  const Eigen::Matrix3d r = RotationFromRollPitchHeading(0, 0, M_PI / 2);
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  // Pitch up 30 deg: forward gets a negative down component.
  const Eigen::Matrix3d p = RotationFromRollPitchHeading(0, M_PI / 6, 0);
  EXPECT_NEAR((p * Eigen::Vector3d::UnitX()).z(), -0.5, 1e-12);
  // Roll 90 deg to starboard: body y (starboard) points down.
  const Eigen::Matrix3d q = RotationFromRollPitchHeading(M_PI / 2, 0, 0);
  EXPECT_TRUE((q * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  // Composition order: R = Rz Ry Rx.
  const Eigen::Matrix3d full = RotationFromRollPitchHeading(0.1, -0.2, 2.5);
  const Eigen::Matrix3d expected = RotationFromRollPitchHeading(0, 0, 2.5) * RotationFromRollPitchHeading(0, -0.2, 0) *
                                   RotationFromRollPitchHeading(0.1, 0, 0);
  EXPECT_TRUE(full.isApprox(expected, 1e-12));
}

TEST(Rotation, RollPitchHeadingRoundTrip) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-M_PI + 1e-6, M_PI), pitch(-M_PI / 2 + 1e-3, M_PI / 2 - 1e-3);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d rpy(angle(rng), pitch(rng), angle(rng));
    const Eigen::Vector3d back = RollPitchHeadingFromRotation(RotationFromRollPitchHeading(rpy));
    EXPECT_NEAR(WrapAngle(back.x() - rpy.x()), 0, 1e-9);
    EXPECT_NEAR(back.y() - rpy.y(), 0, 1e-9);
    EXPECT_NEAR(WrapAngle(back.z() - rpy.z()), 0, 1e-9);
  }
}

TEST(Rotation, GimbalLockKeepsTheRotation) {
  const Eigen::Matrix3d r = RotationFromRollPitchHeading(0.3, M_PI / 2, 1.0);
  const Eigen::Vector3d rpy = RollPitchHeadingFromRotation(r);
  EXPECT_DOUBLE_EQ(rpy.x(), 0.0);
  EXPECT_TRUE(RotationFromRollPitchHeading(rpy).isApprox(r, 1e-7));
}

TEST(Rotation, XyzEulerRoundTripAndOrder) {
  const Eigen::Vector3d a(-0.12, -0.0077, -3.131);
  const Eigen::Matrix3d r = RotationFromXyzEuler(a);
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()))
                                       .toRotationMatrix();
  EXPECT_TRUE(r.isApprox(expected, 1e-12));
  EXPECT_TRUE(XyzEulerFromRotation(r).isApprox(a, 1e-9));
}

TEST(Rotation, WrapAngle) {
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(7.0), 7.0 - 2 * M_PI, 1e-12);
}

TEST(Rigid3, ComposeInverseAndApply) {
  const Rigid3 world_from_vehicle(RotationFromRollPitchHeading(0.1, 0.2, 1.3), Eigen::Vector3d(5, -2, 30));
  const Rigid3 vehicle_from_camera(RotationFromRollPitchHeading(0, 0, M_PI / 2), Eigen::Vector3d(0.6, 0, 0.3));
  const Rigid3 world_from_camera = world_from_vehicle * vehicle_from_camera;
  const Eigen::Vector3d point_in_camera(0.3, -0.2, 2.0);
  EXPECT_TRUE((world_from_camera * point_in_camera)
                  .isApprox(world_from_vehicle * (vehicle_from_camera * point_in_camera), 1e-12));
  EXPECT_TRUE((world_from_camera.Inverse() * (world_from_camera * point_in_camera)).isApprox(point_in_camera, 1e-12));
  EXPECT_TRUE((world_from_camera.Matrix() * world_from_camera.Inverse().Matrix()).isIdentity(1e-12));
}

TEST(Rigid3, InterpolateHalfway) {
  const Rigid3 a(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0));
  const Rigid3 b(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(2, 4, 6));
  const Rigid3 m = Interpolate(a, b, 0.5);
  EXPECT_TRUE(m.translation.isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_NEAR(RotationAngleBetween(a.rotation, m.rotation), 0.5, 1e-12);
}

}  // namespace
}  // namespace seamap
