#include <gtest/gtest.h>

#include "seamap/core/error.h"
#include "seamap/geo/geodesy.h"

namespace seamap {
namespace {

TEST(Geodesy, UtmKnownValue) {
  // GeographicLib's documented example (example-UTMUPS.cpp): Baghdad.
  const UtmZone zone = UtmZoneOf(33.3, 44.4);
  EXPECT_EQ(zone.zone, 38);
  EXPECT_TRUE(zone.north);
  EXPECT_EQ(zone.Epsg(), 32638);
  EXPECT_EQ(zone.Name(), "38N");
  const Eigen::Vector2d en = GeodeticToUtm(33.3, 44.4, zone);
  EXPECT_NEAR(en.x(), 444140.54, 0.01);
  EXPECT_NEAR(en.y(), 3684706.36, 0.01);
  const Eigen::Vector2d ll = UtmToGeodetic(en, zone);
  EXPECT_NEAR(ll.x(), 33.3, 1e-9);
  EXPECT_NEAR(ll.y(), 44.4, 1e-9);
}

TEST(Geodesy, SouthernHemisphereAndZoneExceptions) {
  const UtmZone tasmania = UtmZoneOf(-43.0723, 147.9455);
  EXPECT_EQ(tasmania.zone, 55);
  EXPECT_FALSE(tasmania.north);
  EXPECT_EQ(tasmania.Epsg(), 32755);
  const Eigen::Vector2d en = GeodeticToUtm(-43.0723, 147.9455, tasmania);
  EXPECT_GT(en.y(), 5.0e6);  // false northing of the southern hemisphere
  EXPECT_LT(en.y(), 1.0e7);
  EXPECT_EQ(UtmZoneOf(60.5, 5.5).zone, 32);  // south-west Norway exception
  EXPECT_THROW(UtmZoneOf(85.0, 10.0), Error);
}

TEST(Geodesy, NeighbouringZoneAcrossTheEquator) {
  // A point just north of the equator expressed in a southern zone keeps continuity.
  const UtmZone south{31, false};
  const Eigen::Vector2d a = GeodeticToUtm(-0.0001, 3.0, south), b = GeodeticToUtm(0.0001, 3.0, south);
  EXPECT_NEAR(b.y() - a.y(), 22.1, 0.1);
}

TEST(Geodesy, LocalNedRoundTripAndAxes) {
  const LocalNedFrame frame({-43.0723, 147.9455, 0.0});
  // 0.001 deg of latitude north is about 111 m north; NED x is north.
  const Eigen::Vector3d n = frame.ToNed({-43.0713, 147.9455, 0.0});
  EXPECT_NEAR(n.x(), 111.1, 0.3);
  EXPECT_NEAR(n.y(), 0.0, 1e-6);
  const Eigen::Vector3d e = frame.ToNed({-43.0723, 147.9465, 0.0});
  EXPECT_NEAR(e.y(), 81.4, 0.3);  // cos(43 deg) * 111.3 m
  EXPECT_NEAR(e.x(), 0.0, 0.01);  // a parallel leaves the tangent plane's east axis by < 1 mm here
  const Eigen::Vector3d d = frame.ToNed({-43.0723, 147.9455, -30.0});
  EXPECT_NEAR(d.z(), 30.0, 1e-9);  // below the ellipsoid is positive down
  const Eigen::Vector3d p(123.4, -56.7, 28.9);
  const GeodeticPoint g = frame.ToGeodetic(p);
  EXPECT_TRUE(frame.ToNed(g).isApprox(p, 1e-9));
  const LocalNedFrame copy = frame;
  EXPECT_TRUE(copy.ToNed(g).isApprox(p, 1e-9));
}

}  // namespace
}  // namespace seamap
