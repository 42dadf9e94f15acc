// Geodesy on GeographicLib: WGS84 <-> local NED at the mission origin <-> UTM.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

namespace GeographicLib {
class LocalCartesian;
}

namespace seamap {

struct GeodeticPoint {
  double latitude_deg = 0.0;
  double longitude_deg = 0.0;
  double height_m = 0.0;  // above the WGS84 ellipsoid (the sea surface at the origin is 0)
};

// A local North-East-Down frame tangent to the ellipsoid at `origin`.
class LocalNedFrame {
 public:
  explicit LocalNedFrame(const GeodeticPoint& origin);
  ~LocalNedFrame();
  LocalNedFrame(const LocalNedFrame& other);
  LocalNedFrame& operator=(const LocalNedFrame& other);

  const GeodeticPoint& origin() const { return origin_; }
  Eigen::Vector3d ToNed(const GeodeticPoint& point) const;
  GeodeticPoint ToGeodetic(const Eigen::Vector3d& ned_m) const;

 private:
  GeodeticPoint origin_;
  std::unique_ptr<GeographicLib::LocalCartesian> enu_;
};

// A UTM zone with its EPSG code (WGS84 / UTM: 326zz north, 327zz south).
struct UtmZone {
  int zone = 0;  // 1..60
  bool north = true;
  int Epsg() const { return (north ? 32600 : 32700) + zone; }
  std::string Name() const;  // "55S"
};

// The standard UTM zone of a point (Norway/Svalbard exceptions included).
// Throws Error outside UTM's latitude range (polar regions need UPS).
UtmZone UtmZoneOf(double latitude_deg, double longitude_deg);

// Easting/northing (m) of a geodetic point in a given (possibly neighbouring) zone.
Eigen::Vector2d GeodeticToUtm(double latitude_deg, double longitude_deg, const UtmZone& zone);
// Latitude/longitude (deg) of a UTM easting/northing in `zone`.
Eigen::Vector2d UtmToGeodetic(const Eigen::Vector2d& easting_northing_m, const UtmZone& zone);

// A point of `frame` as (easting, northing, ellipsoidal height) in `zone`
// (m), and back: exact, through geodetic coordinates.
Eigen::Vector3d NedToUtm(const LocalNedFrame& frame, const UtmZone& zone, const Eigen::Vector3d& ned_m);
Eigen::Vector3d UtmToNed(const LocalNedFrame& frame, const UtmZone& zone, const Eigen::Vector3d& enh_m);

}  // namespace seamap
