#include <gtest/gtest.h>

#include "seamap/geometry/rotation.h"
#include "seamap/nav/navigation.h"

namespace seamap {
namespace {

TEST(Navigation, LinearPositionSlerpAttitude) {
  std::vector<NavSample> s(2);
  s[0].time_s = 10;
  s[0].position_ned_m = {0, 0, 20};
  s[0].rpy_rad = {0, 0, 0.2};
  s[0].altitude_m = 2.0;
  s[1].time_s = 12;
  s[1].position_ned_m = {2, 4, 22};
  s[1].rpy_rad = {0, 0, 0.6};
  s[1].altitude_m = 3.0;
  const NavSample m = InterpolateNav(s, 10.5);
  EXPECT_TRUE(m.position_ned_m.isApprox(Eigen::Vector3d(0.5, 1.0, 20.5)));
  EXPECT_NEAR(m.rpy_rad.z(), 0.3, 1e-12);
  EXPECT_NEAR(m.altitude_m, 2.25, 1e-12);
  EXPECT_TRUE(InterpolateNav(s, 12).position_ned_m.isApprox(s[1].position_ned_m));
  EXPECT_TRUE(InterpolateNav(s, 10).position_ned_m.isApprox(s[0].position_ned_m));
}

TEST(Navigation, HeadingWrapsThroughNorthTheShortWay) {
  std::vector<NavSample> s(2);
  s[0].time_s = 0;
  s[0].rpy_rad = {0, 0, M_PI - 0.1};
  s[1].time_s = 1;
  s[1].rpy_rad = {0, 0, -M_PI + 0.1};
  EXPECT_NEAR(std::abs(InterpolateNav(s, 0.5).rpy_rad.z()), M_PI, 1e-9);
  EXPECT_NEAR(WrapAngle(InterpolateNav(s, 0.25).rpy_rad.z() - (M_PI - 0.05)), 0, 1e-9);
}

TEST(Navigation, WorldFromVehicle) {
  NavSample s;
  s.position_ned_m = {1, 2, 3};
  s.rpy_rad = {0, 0, M_PI / 2};
  EXPECT_TRUE((s.WorldFromVehicle() * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(1, 3, 3)));
}

}  // namespace
}  // namespace seamap
