#include "seamap/formats/trajectory.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {
const std::vector<std::string> kColumns = {
    "time_s",         "left",          "latitude_deg",  "longitude_deg",   "north_m",        "east_m",
    "depth_m",        "roll_rad",      "pitch_rad",     "heading_rad",     "cam_x_m",        "cam_y_m",
    "cam_z_m",        "cam_qw",        "cam_qx",        "cam_qy",          "cam_qz",         "sigma_north_m",
    "sigma_east_m",   "sigma_depth_m", "sigma_roll_rad", "sigma_pitch_rad", "sigma_heading_rad", "bridged"};
// Columns that files of an earlier version lack.
constexpr size_t kRequiredColumns = 23;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

void WriteTrajectoryCsv(const std::vector<TrajectoryRow>& rows, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  for (size_t i = 0; i < kColumns.size(); ++i) s << (i ? "," : "") << kColumns[i];
  s << '\n';
  for (const TrajectoryRow& r : rows) {
    if (r.left.find(',') != std::string::npos) throw IoError(path, "cannot write an image name with a comma: " + r.left);
    s << FormatFixed(r.time_s, 6) << ',' << r.left << ',';
    s << (r.has_geodetic ? FormatFixed(r.latitude_deg, 10) : "") << ','
      << (r.has_geodetic ? FormatFixed(r.longitude_deg, 10) : "");
    for (int k = 0; k < 3; ++k) s << ',' << (r.has_vehicle ? FormatFixed(r.position_ned_m[k], 6) : "");
    for (int k = 0; k < 3; ++k) s << ',' << (r.has_vehicle ? FormatFixed(r.rpy_rad[k], 9) : "");
    const Eigen::Vector3d& t = r.world_from_camera.translation;
    const Eigen::Quaterniond& q = r.world_from_camera.rotation;
    for (int k = 0; k < 3; ++k) s << ',' << (r.has_camera ? FormatFixed(t[k], 6) : "");
    for (double v : {q.w(), q.x(), q.y(), q.z()}) s << ',' << (r.has_camera ? FormatFixed(v, 12) : "");
    for (int k = 0; k < 6; ++k) s << ',' << FormatNumber(r.sigma[k], 6);
    s << ',' << (r.bridged ? 1 : 0) << '\n';
  }
  out.Commit();
}

std::vector<TrajectoryRow> ReadTrajectoryCsv(const std::string& path) {
  CsvReader csv(path);
  std::vector<int> c(kColumns.size());
  for (size_t i = 0; i < kColumns.size(); ++i) {
    c[i] = i < kRequiredColumns ? csv.RequireColumn(kColumns[i]) : csv.Column(kColumns[i]);
  }
  std::vector<TrajectoryRow> rows;
  auto opt = [&](int k) { return csv.OptionalDouble(c[k]); };
  while (csv.Next()) {
    TrajectoryRow r;
    r.time_s = csv.Double(c[0]);
    r.left = csv.String(c[1]);
    const auto lat = opt(2), lon = opt(3);
    r.has_geodetic = lat && lon;
    if (r.has_geodetic) {
      r.latitude_deg = *lat;
      r.longitude_deg = *lon;
    }
    r.has_vehicle = opt(4).has_value();
    if (r.has_vehicle) {
      for (int k = 0; k < 3; ++k) r.position_ned_m[k] = csv.Double(c[4 + k]);
      for (int k = 0; k < 3; ++k) r.rpy_rad[k] = csv.Double(c[7 + k]);
    }
    r.has_camera = opt(10).has_value();
    if (r.has_camera) {
      const Eigen::Vector3d t(csv.Double(c[10]), csv.Double(c[11]), csv.Double(c[12]));
      const Eigen::Quaterniond q(csv.Double(c[13]), csv.Double(c[14]), csv.Double(c[15]), csv.Double(c[16]));
      if (std::abs(q.norm() - 1.0) > 1e-6) csv.Fail("cam_q*: expected a unit quaternion");
      r.world_from_camera = Rigid3(q, t);
    }
    for (int k = 0; k < 6; ++k) r.sigma[k] = opt(17 + k).value_or(kNaN);
    if (c[23] >= 0) {
      const long bridged = csv.Integer(c[23]);
      if (bridged != 0 && bridged != 1) csv.Fail("bridged: expected 0 or 1");
      r.bridged = bridged == 1;
    }
    rows.push_back(r);
  }
  return rows;
}

void WriteTrajectoryGeojson(const std::vector<TrajectoryRow>& rows, const std::string& name, const std::string& path) {
  using nlohmann::json;
  json line = json::array();
  json features = json::array();
  for (const TrajectoryRow& r : rows) {
    if (!r.has_geodetic) continue;
    const double depth = r.has_vehicle ? r.position_ned_m.z() : kNaN;
    json coords = {r.longitude_deg, r.latitude_deg};
    if (std::isfinite(depth)) coords.push_back(-depth);
    line.push_back(coords);
    json props = {{"time_s", r.time_s}, {"left", r.left}};
    if (r.bridged) props["bridged"] = true;
    if (std::isfinite(depth)) props["depth_m"] = depth;
    if (r.has_vehicle) props["heading_rad"] = r.rpy_rad.z();
    const char* names[] = {"sigma_north_m", "sigma_east_m", "sigma_depth_m", "sigma_roll_rad", "sigma_pitch_rad",
                           "sigma_heading_rad"};
    for (int k = 0; k < 6; ++k) {
      // The CSV's 6 significant digits: more would be noise.
      if (std::isfinite(r.sigma[k])) props[names[k]] = std::stod(FormatNumber(r.sigma[k], 6));
    }
    features.push_back({{"type", "Feature"}, {"geometry", {{"type", "Point"}, {"coordinates", coords}}},
                        {"properties", props}});
  }
  json track = {{"type", "Feature"},
                {"geometry", {{"type", "LineString"}, {"coordinates", line}}},
                {"properties", {{"name", name}, {"kind", "track"}, {"format_version", kTrajectoryFormatVersion}}}};
  features.insert(features.begin(), track);
  const json doc = {{"type", "FeatureCollection"}, {"name", name}, {"features", features}};
  WriteFileAtomic(path, doc.dump(1) + "\n");
}

}  // namespace seamap
