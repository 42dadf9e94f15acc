#include "seamap/formats/mission.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include "core/yaml_file.h"
#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/geometry/rotation.h"
#include "seamap/nav/limits.h"

namespace seamap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Reads mission.yaml keys with errors that name the file, the line and the key path.
class YamlDoc {
 public:
  explicit YamlDoc(const fs::path& path) : path_(path.string()), root_(internal::LoadYamlFile(path_)) {
    if (!root_.IsMap()) throw InputError(path_, 1, "expected a YAML mapping at the top level");
  }
  const YAML::Node& root() const { return root_; }

  YAML::Node Require(const YAML::Node& parent, const std::string& key, const std::string& key_path) const {
    if (!parent.IsMap()) {
      const std::string where = key_path.find('.') == std::string::npos
                                    ? "the top level"
                                    : "'" + key_path.substr(0, key_path.rfind('.')) + "'";
      throw InputError(path_, parent.Mark().line + 1,
                       "expected a mapping at " + where + " (for key '" + key_path + "')");
    }
    const YAML::Node n = parent[key];
    if (!n) throw InputError(path_, parent.Mark().line + 1, "missing required key '" + key_path + "'");
    return n;
  }
  double Number(const YAML::Node& n, const std::string& key_path) const {
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) throw YAML::Exception(n.Mark(), "not finite");
      return v;
    } catch (const YAML::Exception&) {
      throw InputError(path_, n.Mark().line + 1, "key '" + key_path + "': expected a finite number");
    }
  }
  std::string String(const YAML::Node& n, const std::string& key_path) const {
    if (!n.IsScalar() || n.as<std::string>().empty()) {
      throw InputError(path_, n.Mark().line + 1, "key '" + key_path + "': expected a non-empty string");
    }
    return n.as<std::string>();
  }
  Eigen::Vector3d Vector3(const YAML::Node& n, const std::string& key_path) const {
    if (!n.IsSequence() || n.size() != 3) {
      throw InputError(path_, n.Mark().line + 1, "key '" + key_path + "': expected a list of 3 numbers");
    }
    return {Number(n[0], key_path + "[0]"), Number(n[1], key_path + "[1]"), Number(n[2], key_path + "[2]")};
  }
  // Every key of mapping `n` (at `key_path`, "" = the top level) must be one of `known`.
  void CheckKeys(const YAML::Node& n, const std::string& key_path, const std::set<std::string>& known) const {
    if (!n.IsMap()) return;
    for (const auto& kv : n) {
      const std::string key = kv.first.as<std::string>();
      if (!known.count(key)) {
        Fail(kv.first, fmt::format("unknown key '{}{}' (expected one of: {})", key_path.empty() ? "" : key_path + ".",
                                   key, fmt::join(known, ", ")));
      }
    }
  }
  [[noreturn]] void Fail(const YAML::Node& n, const std::string& what) const {
    throw InputError(path_, n.Mark().line + 1, what);
  }

 private:
  std::string path_;
  YAML::Node root_;
};

void CheckIncreasing(const CsvReader& csv, double previous, double t, bool first) {
  if (!first && t == previous) csv.Fail(fmt::format("duplicate time_s {:.6f} (times must be strictly increasing)", t));
  if (!first && t < previous) {
    csv.Fail(fmt::format("time_s {:.6f} is before the previous record's {:.6f} (times must be strictly increasing)", t,
                         previous));
  }
}

void CheckLatLon(const CsvReader& csv, double lat, double lon) {
  if (lat < -90 || lat > 90) csv.Fail(fmt::format("latitude_deg {} outside [-90, 90]", lat));
  if (lon < -180 || lon > 360) csv.Fail(fmt::format("longitude_deg {} outside [-180, 360]", lon));
}

NavSensor ReadSensor(const YamlDoc& doc, const YAML::Node& n, const fs::path& base, size_t i) {
  const std::string at = fmt::format("navigation.sensors[{}]", i);
  NavSensor s;
  s.line = n.Mark().line + 1;
  const std::string type = doc.String(doc.Require(n, "type", at + ".type"), at + ".type");
  s.format = doc.String(doc.Require(n, "format", at + ".format"), at + ".format");
  s.path = base / doc.String(doc.Require(n, "path", at + ".path"), at + ".path");
  std::vector<std::string> formats;
  if (type == "dvl") {
    s.type = NavSensorType::kDvl;
    formats = {"pd0", "csv"};
  } else if (type == "attitude") {
    s.type = NavSensorType::kAttitude;
    formats = {"nmea", "csv", "pd0"};
  } else if (type == "depth") {
    s.type = NavSensorType::kDepth;
    formats = {"csv", "pd0"};
  } else if (type == "fix") {
    s.type = NavSensorType::kFix;
    formats = {"nmea", "csv"};
  } else {
    doc.Fail(n["type"], fmt::format("{}.type '{}': expected dvl, attitude, depth or fix", at, type));
  }
  if (std::find(formats.begin(), formats.end(), s.format) == formats.end()) {
    doc.Fail(n["format"],
             fmt::format("{}.format '{}': a {} sensor reads {}", at, s.format, type, fmt::join(formats, ", ")));
  }
  if (n["xyz_m"]) s.xyz_m = doc.Vector3(n["xyz_m"], at + ".xyz_m");
  if (n["rpy_rad"]) s.rpy_rad = doc.Vector3(n["rpy_rad"], at + ".rpy_rad");
  if (n["time_offset_s"]) s.time_offset_s = doc.Number(n["time_offset_s"], at + ".time_offset_s");
  if (n["sigma_h_m"]) {
    s.sigma_h_m = doc.Number(n["sigma_h_m"], at + ".sigma_h_m");
    if (!(s.sigma_h_m > 0)) doc.Fail(n["sigma_h_m"], at + ".sigma_h_m: expected a positive 1-sigma in metres");
  }
  if (s.type == NavSensorType::kFix && s.format == "nmea" && std::isnan(s.sigma_h_m)) {
    doc.Fail(n, at + ": an NMEA fix sensor needs sigma_h_m (NMEA gives no usable 1-sigma)");
  }
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    static const std::set<std::string> kKnown = {"type",    "format",        "path",     "xyz_m",
                                                 "rpy_rad", "time_offset_s", "sigma_h_m"};
    if (!kKnown.count(key)) doc.Fail(kv.first, fmt::format("{}: unknown key '{}'", at, key));
  }
  return s;
}

}  // namespace

const char* NavSensorTypeName(NavSensorType type) {
  switch (type) {
    case NavSensorType::kDvl:
      return "dvl";
    case NavSensorType::kAttitude:
      return "attitude";
    case NavSensorType::kDepth:
      return "depth";
    case NavSensorType::kFix:
      return "fix";
  }
  return "?";
}

Rigid3 PanTiltMount::VehicleFromCamera(double pan_rad, double tilt_rad) const {
  const Rigid3 pan(Eigen::Matrix3d(Eigen::AngleAxisd(pan_rad, Eigen::Vector3d::UnitZ())), Eigen::Vector3d::Zero());
  const Rigid3 tilt(Eigen::Matrix3d(Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitY())), Eigen::Vector3d::Zero());
  return vehicle_T_pan * pan * pan_T_tilt * tilt * tilt_T_camera;
}

Rigid3 MissionDescription::VehicleFromCamera() const {
  return Rigid3(RotationFromRollPitchHeading(camera_rpy_rad), camera_xyz_m);
}

MissionDescription ReadMissionYaml(const fs::path& path) {
  const YamlDoc doc(path);
  const YAML::Node& root = doc.root();
  const fs::path base = fs::absolute(path).parent_path();
  MissionDescription m;
  const YAML::Node version = doc.Require(root, "format_version", "format_version");
  if (doc.Number(version, "format_version") != MissionDescription::kFormatVersion) {
    doc.Fail(version, fmt::format("format_version {}: this seamap reads mission format version {}",
                                  version.as<std::string>(), MissionDescription::kFormatVersion));
  }
  doc.CheckKeys(root, "", {"format_version", "name", "origin", "camera", "camera_ring", "navigation"});
  m.name = root["name"] ? doc.String(root["name"], "name") : path.parent_path().filename().string();
  const YAML::Node origin = doc.Require(root, "origin", "origin");
  m.origin.latitude_deg = doc.Number(doc.Require(origin, "latitude_deg", "origin.latitude_deg"), "origin.latitude_deg");
  m.origin.longitude_deg =
      doc.Number(doc.Require(origin, "longitude_deg", "origin.longitude_deg"), "origin.longitude_deg");
  if (std::abs(m.origin.latitude_deg) > 90) doc.Fail(origin, "origin.latitude_deg: expected a value in [-90, 90]");
  if (m.origin.longitude_deg < -180 || m.origin.longitude_deg > 360) {
    doc.Fail(origin, "origin.longitude_deg: expected a value in [-180, 360]");
  }
  const YAML::Node camera = doc.Require(root, "camera", "camera");
  doc.CheckKeys(camera, "camera", {"calibration", "index", "vehicle_T_camera", "pan_tilt"});
  m.calibration = base / doc.String(doc.Require(camera, "calibration", "camera.calibration"), "camera.calibration");
  m.index = base / doc.String(doc.Require(camera, "index", "camera.index"), "camera.index");
  auto pose = [&](const YAML::Node& parent, const std::string& key, const std::string& path) {
    const YAML::Node n = doc.Require(parent, key, path);
    const Eigen::Vector3d xyz = doc.Vector3(doc.Require(n, "xyz_m", path + ".xyz_m"), path + ".xyz_m");
    const Eigen::Vector3d rpy = doc.Vector3(doc.Require(n, "rpy_rad", path + ".rpy_rad"), path + ".rpy_rad");
    return Rigid3(RotationFromRollPitchHeading(rpy), xyz);
  };
  if (const YAML::Node pt = camera["pan_tilt"]) {
    PanTiltMount p;
    p.log = base / doc.String(doc.Require(pt, "log", "camera.pan_tilt.log"), "camera.pan_tilt.log");
    p.vehicle_T_pan = pose(pt, "vehicle_T_pan", "camera.pan_tilt.vehicle_T_pan");
    p.pan_T_tilt = pose(pt, "pan_T_tilt", "camera.pan_tilt.pan_T_tilt");
    p.tilt_T_camera = pose(pt, "tilt_T_camera", "camera.pan_tilt.tilt_T_camera");
    if (pt["time_offset_s"]) p.time_offset_s = doc.Number(pt["time_offset_s"], "camera.pan_tilt.time_offset_s");
    m.pan_tilt = p;
    const Rigid3 zero = p.VehicleFromCamera(0.0, 0.0);
    m.camera_xyz_m = zero.translation;
    m.camera_rpy_rad = RollPitchHeadingFromRotation(zero.RotationMatrix());
    if (camera["vehicle_T_camera"])
      doc.Fail(camera["vehicle_T_camera"], "camera: give vehicle_T_camera or pan_tilt, not both");
  } else if (const YAML::Node mount = camera["vehicle_T_camera"]) {
    m.camera_xyz_m =
        doc.Vector3(doc.Require(mount, "xyz_m", "camera.vehicle_T_camera.xyz_m"), "camera.vehicle_T_camera.xyz_m");
    m.camera_rpy_rad = doc.Vector3(doc.Require(mount, "rpy_rad", "camera.vehicle_T_camera.rpy_rad"),
                                   "camera.vehicle_T_camera.rpy_rad");
  } else {
    doc.Fail(camera,
             "missing required key 'camera.vehicle_T_camera' (pose of the left camera in the vehicle frame) "
             "or 'camera.pan_tilt'");
  }
  if (const YAML::Node ring = root["camera_ring"]) {
    doc.CheckKeys(ring, "camera_ring", {"calibration", "index", "vehicle_T_ring"});
    CameraRingDescription r;
    r.calibration =
        base / doc.String(doc.Require(ring, "calibration", "camera_ring.calibration"), "camera_ring.calibration");
    r.index = base / doc.String(doc.Require(ring, "index", "camera_ring.index"), "camera_ring.index");
    r.vehicle_T_ring = pose(ring, "vehicle_T_ring", "camera_ring.vehicle_T_ring");
    m.ring = r;
  }
  const YAML::Node nav = doc.Require(root, "navigation", "navigation");
  doc.CheckKeys(nav, "navigation", {"solution", "fixes", "sensors", "initial_position", "sigma"});
  if (const YAML::Node sensors = nav["sensors"]) {
    if (!sensors.IsSequence() || sensors.size() == 0)
      doc.Fail(sensors, "navigation.sensors: expected a non-empty list");
    for (size_t i = 0; i < sensors.size(); ++i) m.sensors.push_back(ReadSensor(doc, sensors[i], base, i));
    bool dvl = false, attitude = false;
    for (const NavSensor& s : m.sensors) {
      dvl = dvl || s.type == NavSensorType::kDvl;
      attitude = attitude || s.type == NavSensorType::kAttitude;
    }
    if (!dvl || !attitude) {
      doc.Fail(sensors,
               "navigation.sensors: expected at least a dvl and an attitude sensor (dead reckoning needs both)");
    }
  }
  if (nav["solution"]) {
    m.nav_solution = base / doc.String(nav["solution"], "navigation.solution");
  } else if (m.sensors.empty()) {
    doc.Fail(nav, "missing required key 'navigation.solution' (or 'navigation.sensors' with raw logs)");
  }
  if (nav["fixes"]) m.fixes = base / doc.String(nav["fixes"], "navigation.fixes");
  if (const YAML::Node start = nav["initial_position"]) {
    GeodeticPoint g;
    g.latitude_deg = doc.Number(doc.Require(start, "latitude_deg", "navigation.initial_position.latitude_deg"),
                                "navigation.initial_position.latitude_deg");
    g.longitude_deg = doc.Number(doc.Require(start, "longitude_deg", "navigation.initial_position.longitude_deg"),
                                 "navigation.initial_position.longitude_deg");
    m.initial_position = g;
  }
  if (const YAML::Node sigma = nav["sigma"]) {
    auto read = [&](const char* key, double* value) {
      if (sigma[key]) {
        *value = doc.Number(sigma[key], std::string("navigation.sigma.") + key);
        if (!(*value > 0)) doc.Fail(sigma[key], std::string("navigation.sigma.") + key + ": expected a positive value");
      }
    };
    read("velocity_mps", &m.sigma.velocity_mps);
    read("heading_rad", &m.sigma.heading_rad);
    read("heading_noise_rad", &m.sigma.heading_noise_rad);
    read("roll_pitch_rad", &m.sigma.roll_pitch_rad);
    read("depth_m", &m.sigma.depth_m);
    read("dvl_scale", &m.sigma.dvl_scale);
  }
  return m;
}

void WriteMissionYaml(const MissionDescription& m, const fs::path& path) {
  const fs::path base = fs::absolute(path).parent_path();
  auto rel = [&](const fs::path& p) { return fs::relative(p, base).generic_string(); };
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::BeginMap;
  out << YAML::Key << "format_version" << YAML::Value << MissionDescription::kFormatVersion;
  out << YAML::Key << "name" << YAML::Value << m.name;
  out << YAML::Key << "origin" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "latitude_deg"
      << YAML::Value << m.origin.latitude_deg << YAML::Key << "longitude_deg" << YAML::Value << m.origin.longitude_deg
      << YAML::EndMap;
  out << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "calibration" << YAML::Value << rel(m.calibration);
  out << YAML::Key << "index" << YAML::Value << rel(m.index);
  auto emit_pose = [&](const char* key, const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
    out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "xyz_m" << YAML::Value << YAML::Flow << std::vector<double>{xyz.x(), xyz.y(), xyz.z()};
    out << YAML::Key << "rpy_rad" << YAML::Value << YAML::Flow << std::vector<double>{rpy.x(), rpy.y(), rpy.z()};
    out << YAML::EndMap;
  };
  if (m.pan_tilt) {
    out << YAML::Key << "pan_tilt" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "log" << YAML::Value << rel(m.pan_tilt->log);
    for (const auto& [key, t] : {std::pair<const char*, Rigid3>{"vehicle_T_pan", m.pan_tilt->vehicle_T_pan},
                                 {"pan_T_tilt", m.pan_tilt->pan_T_tilt},
                                 {"tilt_T_camera", m.pan_tilt->tilt_T_camera}}) {
      emit_pose(key, t.translation, RollPitchHeadingFromRotation(t.RotationMatrix()));
    }
    if (m.pan_tilt->time_offset_s != 0) out << YAML::Key << "time_offset_s" << YAML::Value << m.pan_tilt->time_offset_s;
    out << YAML::EndMap;
  } else {
    emit_pose("vehicle_T_camera", m.camera_xyz_m, m.camera_rpy_rad);
  }
  out << YAML::EndMap;
  if (m.ring) {
    out << YAML::Key << "camera_ring" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "calibration" << YAML::Value << rel(m.ring->calibration);
    out << YAML::Key << "index" << YAML::Value << rel(m.ring->index);
    emit_pose("vehicle_T_ring", m.ring->vehicle_T_ring.translation,
              RollPitchHeadingFromRotation(m.ring->vehicle_T_ring.RotationMatrix()));
    out << YAML::EndMap;
  }
  out << YAML::Key << "navigation" << YAML::Value << YAML::BeginMap;
  if (!m.nav_solution.empty()) out << YAML::Key << "solution" << YAML::Value << rel(m.nav_solution);
  if (m.fixes) out << YAML::Key << "fixes" << YAML::Value << rel(*m.fixes);
  if (!m.sensors.empty()) {
    out << YAML::Key << "sensors" << YAML::Value << YAML::BeginSeq;
    for (const NavSensor& s : m.sensors) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "type" << YAML::Value << NavSensorTypeName(s.type)
          << YAML::Key << "format" << YAML::Value << s.format << YAML::Key << "path" << YAML::Value << rel(s.path);
      out << YAML::Key << "xyz_m" << YAML::Value << YAML::Flow
          << std::vector<double>{s.xyz_m.x(), s.xyz_m.y(), s.xyz_m.z()};
      out << YAML::Key << "rpy_rad" << YAML::Value << YAML::Flow
          << std::vector<double>{s.rpy_rad.x(), s.rpy_rad.y(), s.rpy_rad.z()};
      if (s.time_offset_s != 0) out << YAML::Key << "time_offset_s" << YAML::Value << s.time_offset_s;
      if (!std::isnan(s.sigma_h_m)) out << YAML::Key << "sigma_h_m" << YAML::Value << s.sigma_h_m;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  if (m.initial_position) {
    out << YAML::Key << "initial_position" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "latitude_deg"
        << YAML::Value << m.initial_position->latitude_deg << YAML::Key << "longitude_deg" << YAML::Value
        << m.initial_position->longitude_deg << YAML::EndMap;
  }
  out << YAML::Key << "sigma" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "velocity_mps" << YAML::Value << m.sigma.velocity_mps;
  out << YAML::Key << "heading_rad" << YAML::Value << m.sigma.heading_rad;
  out << YAML::Key << "heading_noise_rad" << YAML::Value << m.sigma.heading_noise_rad;
  out << YAML::Key << "dvl_scale" << YAML::Value << m.sigma.dvl_scale;
  out << YAML::Key << "roll_pitch_rad" << YAML::Value << m.sigma.roll_pitch_rad;
  out << YAML::Key << "depth_m" << YAML::Value << m.sigma.depth_m;
  out << YAML::EndMap << YAML::EndMap << YAML::EndMap;
  WriteFileAtomic(path, std::string(out.c_str()) + "\n");
}

namespace {

// A reader's `on_bad`: with `skipped`, the record is listed there.
std::function<void(const InputError&)> SkipInto(std::vector<SkippedRecord>* skipped) {
  if (!skipped) return nullptr;
  return [skipped](const InputError& e) { skipped->push_back({fmt::format("{}:{}", e.file(), e.line()), e.detail()}); };
}

void CheckLimit(const CsvReader& csv, const NavLimit& limit, double value) {
  const std::string why = limit.Violation(value);
  if (!why.empty()) csv.Fail(why);
}

}  // namespace

std::vector<NavRecord> ReadNavCsv(const fs::path& path, std::vector<SkippedRecord>* skipped) {
  CsvReader csv(path.string());
  const int ct = csv.RequireColumn("time_s"), clat = csv.RequireColumn("latitude_deg"),
            clon = csv.RequireColumn("longitude_deg"), cd = csv.RequireColumn("depth_m"),
            cr = csv.RequireColumn("roll_rad"), cp = csv.RequireColumn("pitch_rad"),
            ch = csv.RequireColumn("heading_rad");
  const int ca = csv.Column("altitude_m"), cvx = csv.Column("vx_mps"), cvy = csv.Column("vy_mps"),
            cvz = csv.Column("vz_mps");
  std::vector<NavRecord> out;
  ForEachRecord(csv, SkipInto(skipped), [&] {
    NavRecord r;
    r.line = csv.line();
    r.time_s = csv.Double(ct);
    CheckIncreasing(csv, out.empty() ? 0 : out.back().time_s, r.time_s, out.empty());
    r.latitude_deg = csv.Double(clat);
    r.longitude_deg = csv.Double(clon);
    CheckLatLon(csv, r.latitude_deg, r.longitude_deg);
    r.depth_m = csv.Double(cd);
    CheckLimit(csv, nav_limits::kDepth, r.depth_m);
    r.rpy_rad = {csv.Double(cr), csv.Double(cp), csv.Double(ch)};
    if (std::abs(r.rpy_rad.x()) > 2 * M_PI || std::abs(r.rpy_rad.y()) > M_PI_2 + 1e-9 ||
        std::abs(r.rpy_rad.z()) > 4 * M_PI) {
      csv.Fail(
          fmt::format("attitude ({}, {}, {}) rad out of range: expected radians with |pitch| <= pi/2 "
                      "(degrees given by mistake?)",
                      r.rpy_rad.x(), r.rpy_rad.y(), r.rpy_rad.z()));
    }
    r.altitude_m = ca >= 0 ? csv.OptionalDouble(ca).value_or(kNaN) : kNaN;
    if (!std::isnan(r.altitude_m)) CheckLimit(csv, nav_limits::kAltitude, r.altitude_m);
    if (cvx >= 0 && cvy >= 0 && cvz >= 0) {
      const auto vx = csv.OptionalDouble(cvx), vy = csv.OptionalDouble(cvy), vz = csv.OptionalDouble(cvz);
      if (vx && vy && vz) {
        r.velocity_body_mps = Eigen::Vector3d(*vx, *vy, *vz);
        for (int k = 0; k < 3; ++k) CheckLimit(csv, nav_limits::kVelocity, (*r.velocity_body_mps)[k]);
      }
    }
    out.push_back(r);
  });
  if (out.size() < 2) {
    throw InputError(
        path.string(), 0,
        fmt::format("expected at least 2 navigation records, found {} good ones{}", out.size(),
                    skipped && !skipped->empty() ? fmt::format(" ({} skipped; the first, {}: {})", skipped->size(),
                                                               skipped->front().where, skipped->front().why)
                                                 : std::string()));
  }
  return out;
}

void WriteNavCsv(const std::vector<NavRecord>& records, const fs::path& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "time_s,latitude_deg,longitude_deg,depth_m,altitude_m,roll_rad,pitch_rad,heading_rad,vx_mps,vy_mps,vz_mps\n";
  for (const NavRecord& r : records) {
    s << FormatFixed(r.time_s, 6) << ',' << FormatFixed(r.latitude_deg, 10) << ',' << FormatFixed(r.longitude_deg, 10)
      << ',' << FormatFixed(r.depth_m, 4) << ',' << FormatFixed(r.altitude_m, 4) << ',' << FormatFixed(r.rpy_rad.x(), 6)
      << ',' << FormatFixed(r.rpy_rad.y(), 6) << ',' << FormatFixed(r.rpy_rad.z(), 6);
    for (int k = 0; k < 3; ++k) s << ',' << (r.velocity_body_mps ? FormatFixed((*r.velocity_body_mps)[k], 4) : "");
    s << '\n';
  }
  out.Commit();
}

std::vector<FixRecord> ReadFixesCsv(const fs::path& path, std::vector<SkippedRecord>* skipped) {
  CsvReader csv(path.string());
  const int ct = csv.RequireColumn("time_s"), clat = csv.RequireColumn("latitude_deg"),
            clon = csv.RequireColumn("longitude_deg"), cs = csv.RequireColumn("sigma_h_m");
  const int cd = csv.Column("depth_m");
  std::vector<FixRecord> out;
  ForEachRecord(csv, SkipInto(skipped), [&] {
    FixRecord f;
    f.line = csv.line();
    f.time_s = csv.Double(ct);
    CheckIncreasing(csv, out.empty() ? 0 : out.back().time_s, f.time_s, out.empty());
    f.latitude_deg = csv.Double(clat);
    f.longitude_deg = csv.Double(clon);
    CheckLatLon(csv, f.latitude_deg, f.longitude_deg);
    f.depth_m = cd >= 0 ? csv.OptionalDouble(cd).value_or(kNaN) : kNaN;
    if (!std::isnan(f.depth_m)) CheckLimit(csv, nav_limits::kDepth, f.depth_m);
    f.sigma_h_m = csv.Double(cs);
    if (!(f.sigma_h_m > 0)) csv.Fail(fmt::format("sigma_h_m {}: expected a positive 1-sigma in metres", f.sigma_h_m));
    CheckLimit(csv, nav_limits::kFixSigma, f.sigma_h_m);
    out.push_back(f);
  });
  return out;
}

void WriteFixesCsv(const std::vector<FixRecord>& fixes, const fs::path& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "time_s,latitude_deg,longitude_deg,depth_m,sigma_h_m\n";
  for (const FixRecord& f : fixes) {
    s << FormatFixed(f.time_s, 6) << ',' << FormatFixed(f.latitude_deg, 10) << ',' << FormatFixed(f.longitude_deg, 10)
      << ',' << FormatFixed(f.depth_m, 3) << ',' << FormatFixed(f.sigma_h_m, 3) << '\n';
  }
  out.Commit();
}

namespace {

// The rows of an image index: strictly increasing time_s and an image name in
// each of `columns`, none empty and none listed twice; at least one row
// (`rows` says what a row is, for the message).
std::vector<RingIndexRecord> ReadImageRows(const fs::path& path, const std::vector<std::string>& columns,
                                           const std::string& rows) {
  CsvReader csv(path.string());
  const int ct = csv.RequireColumn("time_s");
  std::vector<int> cs;
  for (const std::string& c : columns) cs.push_back(csv.RequireColumn(c));
  std::vector<RingIndexRecord> out;
  std::set<std::string> names;
  while (csv.Next()) {
    RingIndexRecord r;
    r.time_s = csv.Double(ct);
    CheckIncreasing(csv, out.empty() ? 0 : out.back().time_s, r.time_s, out.empty());
    r.line = csv.line();
    for (size_t k = 0; k < cs.size(); ++k) {
      const std::string name = csv.String(cs[k]);
      if (name.empty()) csv.Fail("expected an image file name in column '" + columns[k] + "'");
      const auto same = std::find(r.images.begin(), r.images.end(), name);
      if (same != r.images.end()) {
        csv.Fail(columns[same - r.images.begin()] + " and " + columns[k] + " name the same file '" + name + "'");
      }
      if (!names.insert(name).second) csv.Fail("image '" + name + "' is listed twice");
      r.images.push_back(name);
    }
    out.push_back(r);
  }
  if (out.empty()) throw InputError(path.string(), csv.line(), "expected at least one " + rows);
  return out;
}

}  // namespace

std::vector<IndexRecord> ReadImageIndex(const fs::path& path) {
  std::vector<IndexRecord> out;
  for (RingIndexRecord& r : ReadImageRows(path, {"left", "right"}, "image pair")) {
    out.push_back({r.time_s, std::move(r.images[0]), std::move(r.images[1]), r.line});
  }
  return out;
}

void WriteImageIndex(const std::vector<IndexRecord>& records, const fs::path& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "time_s,left,right\n";
  for (const IndexRecord& r : records) s << FormatFixed(r.time_s, 6) << ',' << r.left << ',' << r.right << '\n';
  out.Commit();
}

std::vector<RingIndexRecord> ReadRingIndex(const fs::path& path, int cameras) {
  std::vector<std::string> columns;
  for (int i = 0; i < cameras; ++i) columns.push_back("cam" + std::to_string(i));
  return ReadImageRows(path, columns, "row of ring images");
}

void WriteRingIndex(const std::vector<RingIndexRecord>& records, const fs::path& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "time_s";
  const size_t n = records.empty() ? 0 : records.front().images.size();
  for (size_t i = 0; i < n; ++i) s << ",cam" << i;
  s << '\n';
  for (const RingIndexRecord& r : records) {
    s << FormatFixed(r.time_s, 6);
    for (const std::string& f : r.images) s << ',' << f;
    s << '\n';
  }
  out.Commit();
}

}  // namespace seamap
