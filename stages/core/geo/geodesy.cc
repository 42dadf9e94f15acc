#include "seamap/geo/geodesy.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <GeographicLib/UTMUPS.hpp>

#include "seamap/core/error.h"

namespace seamap {

LocalNedFrame::LocalNedFrame(const GeodeticPoint& origin)
    : origin_(origin),
      enu_(std::make_unique<GeographicLib::LocalCartesian>(origin.latitude_deg, origin.longitude_deg, origin.height_m)) {}

LocalNedFrame::~LocalNedFrame() = default;

LocalNedFrame::LocalNedFrame(const LocalNedFrame& other) : LocalNedFrame(other.origin_) {}

LocalNedFrame& LocalNedFrame::operator=(const LocalNedFrame& other) {
  if (this != &other) {
    origin_ = other.origin_;
    enu_ = std::make_unique<GeographicLib::LocalCartesian>(*other.enu_);
  }
  return *this;
}

Eigen::Vector3d LocalNedFrame::ToNed(const GeodeticPoint& p) const {
  double e, n, u;
  enu_->Forward(p.latitude_deg, p.longitude_deg, p.height_m, e, n, u);
  return {n, e, -u};
}

GeodeticPoint LocalNedFrame::ToGeodetic(const Eigen::Vector3d& ned) const {
  GeodeticPoint p;
  enu_->Reverse(ned.y(), ned.x(), -ned.z(), p.latitude_deg, p.longitude_deg, p.height_m);
  return p;
}

std::string UtmZone::Name() const { return std::to_string(zone) + (north ? "N" : "S"); }

UtmZone UtmZoneOf(double latitude_deg, double longitude_deg) {
  if (!(latitude_deg >= -80.0 && latitude_deg < 84.0)) {
    throw Error("latitude " + std::to_string(latitude_deg) + " deg is outside UTM's range [-80, 84)");
  }
  UtmZone z;
  z.zone = GeographicLib::UTMUPS::StandardZone(latitude_deg, longitude_deg);
  z.north = latitude_deg >= 0.0;
  return z;
}

Eigen::Vector2d GeodeticToUtm(double latitude_deg, double longitude_deg, const UtmZone& zone) {
  int out_zone;
  bool northp;
  double x, y;
  GeographicLib::UTMUPS::Forward(latitude_deg, longitude_deg, out_zone, northp, x, y, zone.zone);
  // Forward picks the hemisphere from the latitude; express it in the requested one.
  if (northp != zone.north) y += zone.north ? -GeographicLib::UTMUPS::UTMShift() : GeographicLib::UTMUPS::UTMShift();
  return {x, y};
}

Eigen::Vector2d UtmToGeodetic(const Eigen::Vector2d& en, const UtmZone& zone) {
  double lat, lon;
  GeographicLib::UTMUPS::Reverse(zone.zone, zone.north, en.x(), en.y(), lat, lon);
  return {lat, lon};
}

Eigen::Vector3d NedToUtm(const LocalNedFrame& frame, const UtmZone& zone, const Eigen::Vector3d& ned) {
  const GeodeticPoint g = frame.ToGeodetic(ned);
  const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, zone);
  return {en.x(), en.y(), g.height_m};
}

Eigen::Vector3d UtmToNed(const LocalNedFrame& frame, const UtmZone& zone, const Eigen::Vector3d& enh) {
  const Eigen::Vector2d ll = UtmToGeodetic(enh.head<2>(), zone);
  return frame.ToNed({ll.x(), ll.y(), enh.z()});
}

}  // namespace seamap
