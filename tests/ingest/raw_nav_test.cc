// `seamap ingest` from the tiny survey's raw sensor logs (PD0 DVL, NMEA
// attitude, depth CSV, USBL CSV): accuracy against ground truth, agreement
// with the vehicle's own dead reckoning, and every bad-input path.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

using testing::CopyTinyMission;
using testing::FreshDir;
using testing::ReadLines;
using testing::TinySurvey;
using testing::WriteLines;

IngestSummary Ingest(const fs::path& mission, const fs::path& out, bool use_fixes = true,
                     const std::string& navigation = "auto") {
  return testing::Ingest(mission, out, use_fixes, navigation, /*check_images=*/false);
}

nlohmann::json Diagnostics(const fs::path& out) {
  return nlohmann::json::parse(ReadTextFile(Workspace(out).Ingest().NavDiagnostics()));
}

nlohmann::json SensorReport(const nlohmann::json& diagnostics, const std::string& type) {
  for (const auto& s : diagnostics["sensors"]) {
    if (s["type"] == type) return s;
  }
  ADD_FAILURE() << "no " << type << " sensor in the diagnostics";
  return {};
}

int64_t CountEnsembles(const fs::path& pd0) {
  Pd0Reader reader(pd0);
  Pd0Ensemble e;
  int64_t n = 0;
  while (reader.Next(&e)) ++n;
  return n;
}

TEST(RawNav, TinySurveyFromRawLogsIsAccurateAndHonest) {
  const fs::path out = FreshDir("RawNav.Tiny") / "out";
  Ingest(TinySurvey(), out);
  const Workspace ws(out);
  const nlohmann::json d = Diagnostics(out);
  EXPECT_EQ(d["navigation"], "sensors");
  const int64_t ensembles = CountEnsembles(TinySurvey() / "nav" / "raw" / "dvl.pd0");
  for (const char* type : {"dvl", "attitude", "depth"}) {
    const nlohmann::json s = SensorReport(d, type);
    EXPECT_EQ(s["records"], ensembles) << type;
    EXPECT_EQ(s["used"], ensembles) << type;
    EXPECT_EQ(s["bad"], 0) << type;
    EXPECT_EQ(s["gaps"], 0) << type;
  }
  // The solution at the sensor rate.
  const auto nav = ReadPosePriors(ws.Ingest().Navigation().string());
  EXPECT_EQ(static_cast<int64_t>(nav.size()), ensembles);
  const auto priors = ReadPosePriors(ws.Ingest().PosePriors().string());
  const auto truth = ReadTrajectoryCsv((TinySurvey() / "gt" / "trajectory.csv").string());
  ASSERT_EQ(priors.size(), truth.size());
  int within = 0;
  for (size_t i = 0; i < priors.size(); ++i) {
    EXPECT_NEAR(priors[i].position_ned_m.z(), truth[i].position_ned_m.z(), 0.06);
    EXPECT_NEAR(priors[i].rpy_rad.x(), truth[i].rpy_rad.x(), 0.006);
    EXPECT_NEAR(priors[i].rpy_rad.y(), truth[i].rpy_rad.y(), 0.006);
    const Eigen::Vector2d e = (priors[i].position_ned_m - truth[i].position_ned_m).head<2>();
    const Eigen::Matrix2d c = priors[i].covariance.topLeftCorner<2, 2>();
    within += e.dot(c.inverse() * e) < 9.21;  // chi-square 2 dof, 0.99
    // The heading is corrected by the estimated compass error; its sigma covers it.
    const double dh = std::remainder(priors[i].rpy_rad.z() - truth[i].rpy_rad.z(), 2 * M_PI);
    EXPECT_LT(std::abs(dh), 3 * std::sqrt(priors[i].covariance(5, 5)) + 0.005) << i;
  }
  EXPECT_GE(within, static_cast<int>(0.95 * priors.size()));
}

// A tiny survey (no images) whose USBL sends many outliers: each one is
// rejected and no good fix is.
TEST(RawNav, InjectedUsblOutliersAreRejected) {
  const fs::path dir = FreshDir("RawNav.Outliers");
  std::string log;
  ASSERT_EQ(testing::RunCommand(testing::SeamapBinary() +
                                    " -q simulate --preset tiny --seed 3 --no-images "
                                    "--usbl-period-s 3 --usbl-outlier-rate 0.3 --out " +
                                    (dir / "m").string(),
                                &log),
            0)
      << log;
  Ingest(dir / "m", dir / "out");
  const auto outliers =
      YAML::LoadFile((dir / "m" / "gt" / "simulation.yaml").string())["usbl_outlier_times_s"].as<std::vector<double>>();
  ASSERT_GE(outliers.size(), 3u);
  const auto fixes = ReadFixes(Workspace(dir / "out").Ingest().Fixes().string());
  int rejected = 0;
  for (const PositionFix& f : fixes) {
    const bool outlier =
        std::any_of(outliers.begin(), outliers.end(), [&](double t) { return std::abs(t - f.time_s) < 1e-3; });
    EXPECT_EQ(f.accepted, !outlier) << f.time_s;
    EXPECT_TRUE(std::isfinite(f.mahalanobis2));
    rejected += !f.accepted;
  }
  EXPECT_EQ(rejected, static_cast<int>(outliers.size()));
  EXPECT_EQ(Diagnostics(dir / "out")["fixes"]["rejected"], rejected);
}

// The raw logs integrate to the vehicle's own DR (nav.csv) when the DVL's
// lever arm is removed; without that correction they drift apart in turns.
TEST(RawNav, RawDeadReckoningMatchesTheVehiclesOwnWithTheLeverArm) {
  const fs::path dir = FreshDir("RawNav.Lever");
  Ingest(TinySurvey(), dir / "raw", false);
  Ingest(TinySurvey(), dir / "solution", false, "solution");
  auto max_difference = [&](const fs::path& a) {
    const auto pa = ReadPosePriors(Workspace(a).Ingest().PosePriors().string());
    const auto pb = ReadPosePriors(Workspace(dir / "solution").Ingest().PosePriors().string());
    double worst = 0;
    for (size_t i = 0; i < pa.size(); ++i) {
      worst = std::max(worst, (pa[i].position_ned_m - pb[i].position_ned_m).head<2>().norm());
    }
    return worst;
  };
  EXPECT_LT(max_difference(dir / "raw"), 0.03);
  const fs::path m = CopyTinyMission("RawNav.NoLever");
  std::vector<std::string> lines = ReadLines(m / "mission.yaml");
  for (std::string& l : lines) {
    const size_t at = l.find("xyz_m: [0.3, 0, 0.4]");
    if (at != std::string::npos) l.replace(at, 20, "xyz_m: [0, 0, 0]");
  }
  WriteLines(m / "mission.yaml", lines);
  Ingest(m, dir / "no_lever", false);
  EXPECT_GT(max_difference(dir / "no_lever"), 0.05);
}

std::vector<char> ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void WriteBytes(const fs::path& p, const std::vector<char>& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

TEST(RawNav, DamagedLogsAreCountedNotFatal) {
  const fs::path m = CopyTinyMission("RawNav.Damaged");
  const fs::path pd0 = m / "nav" / "raw" / "dvl.pd0";
  std::vector<char> bytes = ReadBytes(pd0);
  bytes[bytes.size() / 2] ^= 0x5A;  // one corrupted ensemble
  bytes.resize(bytes.size() - 40);  // a truncated last ensemble
  WriteBytes(pd0, bytes);
  std::vector<std::string> att = ReadLines(m / "nav" / "raw" / "attitude.nmea");
  att[10][12] = att[10][12] == '1' ? '2' : '1';  // bad checksum
  WriteLines(m / "nav" / "raw" / "attitude.nmea", att);
  std::vector<std::string> depth = ReadLines(m / "nav" / "raw" / "depth.csv");
  std::swap(depth[20], depth[21]);  // time going backwards
  WriteLines(m / "nav" / "raw" / "depth.csv", depth);
  const fs::path out = m.parent_path() / "out";
  Ingest(m, out);
  const nlohmann::json d = Diagnostics(out);
  EXPECT_EQ(SensorReport(d, "dvl")["bad"], 2);
  EXPECT_EQ(SensorReport(d, "attitude")["bad"], 1);
  EXPECT_EQ(SensorReport(d, "depth")["backwards"], 1);
  EXPECT_EQ(ReadPosePriors(Workspace(out).Ingest().PosePriors().string()).size(),
            ReadTrajectoryCsv((TinySurvey() / "gt" / "trajectory.csv").string()).size());
}

// Values that parse but cannot be (an empty, NaN or absurd field with a valid
// checksum, an absurd depth) are skipped, counted, listed with their file,
// line and reason; the solution stays finite and close to the clean one's.
TEST(RawNav, ImplausibleRecordsAreSkippedAndListed) {
  const fs::path m = CopyTinyMission("RawNav.Implausible");
  std::vector<std::string> att = ReadLines(m / "nav" / "raw" / "attitude.nmea");
  ASSERT_EQ(att[20].rfind("$PASHR", 0), 0u);
  att[20] = testing::WithNmeaField(att[20], 2, "");        // no heading
  att[30] = testing::WithNmeaField(att[30], 4, "nan");     // roll: not a finite number (malformed)
  att[40] = testing::WithNmeaField(att[40], 2, "999.99");  // heading out of range
  att[50] = testing::WithNmeaField(att[50], 4, "+1e308");  // roll out of range
  WriteLines(m / "nav" / "raw" / "attitude.nmea", att);
  std::vector<std::string> depth = ReadLines(m / "nav" / "raw" / "depth.csv");
  depth[60] = depth[60].substr(0, depth[60].find(',')) + ",1e30";
  WriteLines(m / "nav" / "raw" / "depth.csv", depth);
  const fs::path dir = m.parent_path();
  Ingest(m, dir / "damaged");
  Ingest(TinySurvey(), dir / "clean");

  const nlohmann::json d = Diagnostics(dir / "damaged");
  const nlohmann::json a = SensorReport(d, "attitude"), z = SensorReport(d, "depth");
  EXPECT_EQ(a["implausible"], 3);
  EXPECT_EQ(a["bad"], 1);
  EXPECT_EQ(z["implausible"], 1);
  auto listed = [](const nlohmann::json& s, const std::string& where, const std::string& why) {
    for (const auto& k : s["skipped"]) {
      if (k["where"].get<std::string>().find(where) != std::string::npos &&
          k["why"].get<std::string>().find(why) != std::string::npos) {
        return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(listed(a, "attitude.nmea:21", "no heading")) << a["skipped"].dump();
  EXPECT_TRUE(listed(a, "attitude.nmea:31", "not a finite number")) << a["skipped"].dump();
  EXPECT_TRUE(listed(a, "attitude.nmea:41", "heading 999.99 deg outside [-360, 360]")) << a["skipped"].dump();
  EXPECT_TRUE(listed(a, "attitude.nmea:51", "roll 1e+308 deg outside")) << a["skipped"].dump();
  EXPECT_TRUE(listed(z, "depth.csv:61", "depth 1e+30 m outside")) << z["skipped"].dump();

  const auto damaged = ReadPosePriors(Workspace(dir / "damaged").Ingest().PosePriors().string());
  const auto clean = ReadPosePriors(Workspace(dir / "clean").Ingest().PosePriors().string());
  ASSERT_EQ(damaged.size(), clean.size());
  for (size_t i = 0; i < damaged.size(); ++i) {
    ASSERT_TRUE(damaged[i].position_ned_m.allFinite() && damaged[i].rpy_rad.allFinite()) << i;
    EXPECT_LT((damaged[i].position_ned_m - clean[i].position_ned_m).norm(), 0.02) << i;
    EXPECT_LT((damaged[i].rpy_rad - clean[i].rpy_rad).norm(), 0.005) << i;
  }
  // ingest --strict stops at the first, naming it and the policy.
  testing::ExpectErrorAt([&] { testing::Ingest(m, dir / "strict", true, "auto", false, /*strict=*/true); },
                         (m / "nav" / "raw" / "attitude.nmea").string() + ":21",
                         "no heading (empty or NaN field) (ingest.on_bad_record: fail)");
  EXPECT_FALSE(fs::exists(dir / "strict" / "work" / "ingest"));
}

// A log whose every record is implausible (an attitude CSV in degrees) cannot
// carry the solution: the error names the file, the first skipped record and why.
TEST(RawNav, ALogWithNothingPlausibleIsAnErrorThatSaysWhy) {
  const fs::path m = CopyTinyMission("RawNav.AllImplausible");
  std::vector<std::string> depth = ReadLines(m / "nav" / "raw" / "depth.csv");
  for (size_t k = 1; k < depth.size(); ++k) depth[k] = depth[k].substr(0, depth[k].find(',')) + ",-20000";
  WriteLines(m / "nav" / "raw" / "depth.csv", depth);
  testing::ExpectErrorAt([&] { Ingest(m, m.parent_path() / "out"); }, "depth.csv",
                         "depth.csv:2: depth -20000 m outside [-9000, 11500]");
  EXPECT_FALSE(fs::exists(m.parent_path() / "out" / "work" / "ingest"));
}

TEST(RawNav, AGapIsReportedAndWidensTheCovariance) {
  const fs::path m = CopyTinyMission("RawNav.Gap");
  const fs::path pd0 = m / "nav" / "raw" / "dvl.pd0";
  std::vector<char> bytes = ReadBytes(pd0);
  // Drop 80 ensembles (8 s) from the middle: every ensemble here has the same size.
  const size_t size = static_cast<unsigned char>(bytes[2]) | (static_cast<unsigned char>(bytes[3]) << 8);
  const size_t each = size + 2, n = bytes.size() / each;
  bytes.erase(bytes.begin() + (n / 2) * each, bytes.begin() + (n / 2 + 80) * each);
  WriteBytes(pd0, bytes);
  const fs::path dir = m.parent_path();
  Ingest(m, dir / "gap", false);
  Ingest(TinySurvey(), dir / "full", false);
  const nlohmann::json s = SensorReport(Diagnostics(dir / "gap"), "dvl");
  EXPECT_EQ(s["gaps"], 1);
  EXPECT_NEAR(s["max_gap_s"].get<double>(), 8.1, 0.01);
  const auto gap = ReadPosePriors(Workspace(dir / "gap").Ingest().PosePriors().string());
  const auto full = ReadPosePriors(Workspace(dir / "full").Ingest().PosePriors().string());
  EXPECT_GT(gap.back().covariance(0, 0), full.back().covariance(0, 0) + 1.0);
}

TEST(RawNav, FatalInputIsNamedAndLeavesNothing) {
  {
    const fs::path m = CopyTinyMission("RawNav.ShortAttitude");
    std::vector<std::string> att = ReadLines(m / "nav" / "raw" / "attitude.nmea");
    att.resize(att.size() / 2);
    WriteLines(m / "nav" / "raw" / "attitude.nmea", att);
    testing::ExpectErrorAt([&] { Ingest(m, m.parent_path() / "out"); }, (m / "nav" / "raw" / "attitude.nmea").string(),
                           "but the images need");
    EXPECT_FALSE(fs::exists(m.parent_path() / "out"));
  }
  {
    const fs::path m = CopyTinyMission("RawNav.BadSensor");
    std::vector<std::string> lines = ReadLines(m / "mission.yaml");
    long line = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
      const size_t at = lines[i].find("type: depth");
      if (at != std::string::npos) {
        lines[i].replace(at, 11, "type: sonar");
        line = static_cast<long>(i) + 1;
      }
    }
    WriteLines(m / "mission.yaml", lines);
    testing::ExpectErrorAt([&] { Ingest(m, m.parent_path() / "out"); }, testing::At(m / "mission.yaml", line),
                           "navigation.sensors[2].type 'sonar': expected dvl, attitude, depth or fix");
  }
  {
    const fs::path m = CopyTinyMission("RawNav.NmeaFixWithoutSigma");
    std::vector<std::string> lines = ReadLines(m / "mission.yaml");
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].find("type: depth") != std::string::npos) {
        lines.insert(lines.begin() + static_cast<long>(i) + 1, "    - {type: fix, format: nmea, path: nav/gps.nmea}");
        break;
      }
    }
    WriteLines(m / "mission.yaml", lines);
    testing::ExpectErrorAt([&] { Ingest(m, m.parent_path() / "out"); }, (m / "mission.yaml").string(),
                           "an NMEA fix sensor needs sigma_h_m");
  }
}

}  // namespace
}  // namespace seamap

namespace seamap {
namespace {

// The tiny mission with its camera on a pan/tilt unit whose zero pose is the
// fixed mount, and a joint log `pan(t), tilt(t)` over the navigation span.
fs::path PanTiltMission(const std::string& name, const std::function<Eigen::Vector2d(double)>& angles, double log_t0,
                        double log_t1) {
  const fs::path m = CopyTinyMission(name);
  std::vector<std::string> lines = ReadLines(m / "mission.yaml");
  for (std::string& l : lines) {
    if (l.find("vehicle_T_camera") == std::string::npos) continue;
    l = "  pan_tilt:\n"
        "    log: nav/pan_tilt.csv\n"
        "    vehicle_T_pan: {xyz_m: [0.5, 0, 0.1], rpy_rad: [0, 0, 0]}\n"
        "    pan_T_tilt: {xyz_m: [0, 0, 0.1], rpy_rad: [0, 0, 0]}\n"
        "    tilt_T_camera: {xyz_m: [0, 0, 0], rpy_rad: [0, 0, -1.5707963267948966]}";
  }
  WriteLines(m / "mission.yaml", lines);
  std::ofstream log(m / "nav" / "pan_tilt.csv");
  log << "time_s,pan_rad,tilt_rad\n";
  for (double t = log_t0; t <= log_t1 + 1e-9; t += 0.5) {
    const Eigen::Vector2d a = angles(t);
    log << FormatFixed(t, 6) << ',' << FormatNumber(a.x()) << ',' << FormatNumber(a.y()) << '\n';
  }
  return m;
}

TEST(PanTilt, TheMountChainMovesTheCameraWithTheJoints) {
  const auto index = ReadLines(TinySurvey() / "images" / "index.csv");
  const double t0 = std::stod(index[1]) - 2, t1 = std::stod(index.back()) + 2;
  const fs::path dir = FreshDir("PanTilt.Chain");
  Ingest(TinySurvey(), dir / "fixed", false);
  const auto fixed = ReadTrajectoryCsv(Workspace(dir / "fixed").Products().TrajectoryNavigationCsv().string());
  // Zero joint angles: the chain is the fixed mount.
  const fs::path zero = PanTiltMission(
      "PanTilt.Zero", [](double) { return Eigen::Vector2d::Zero(); }, t0, t1);
  Ingest(zero, dir / "zero", false);
  const auto a = ReadTrajectoryCsv(Workspace(dir / "zero").Products().TrajectoryNavigationCsv().string());
  ASSERT_EQ(a.size(), fixed.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((a[i].world_from_camera.translation - fixed[i].world_from_camera.translation).norm(), 1e-6);
    EXPECT_LT(RotationAngleBetween(a[i].world_from_camera.rotation, fixed[i].world_from_camera.rotation), 1e-6);
  }
  // Tilt sweeping linearly: each pair's mount is the chain at the interpolated angle.
  auto sweep = [&](double t) { return Eigen::Vector2d(0.3, -0.2 + 0.4 * (t - t0) / (t1 - t0)); };
  const fs::path moving = PanTiltMission("PanTilt.Sweep", sweep, t0, t1);
  Ingest(moving, dir / "sweep", false);
  const auto pairs = ReadImageList(Workspace(dir / "sweep").Ingest().Images().string());
  const auto b = ReadTrajectoryCsv(Workspace(dir / "sweep").Products().TrajectoryNavigationCsv().string());
  const auto priors = ReadPosePriors(Workspace(dir / "sweep").Ingest().PosePriors().string());
  const MissionDescription m = ReadMissionYaml(moving / "mission.yaml");
  for (size_t i = 0; i < pairs.size(); ++i) {
    ASSERT_TRUE(pairs[i].vehicle_from_camera.has_value());
    const Eigen::Vector2d angle = sweep(pairs[i].time_s);
    const Rigid3 expected = m.pan_tilt->VehicleFromCamera(angle.x(), angle.y());
    EXPECT_LT(RotationAngleBetween(pairs[i].vehicle_from_camera->rotation, expected.rotation), 1e-6) << i;
    // The tilt axis sits 0.1 m above the pan axis: the camera centre swings with the tilt.
    EXPECT_LT((pairs[i].vehicle_from_camera->translation - expected.translation).norm(), 1e-9) << i;
    const Rigid3 world = priors[i].WorldFromVehicle() * expected;
    EXPECT_LT((b[i].world_from_camera.translation - world.translation).norm(), 1e-5) << i;
    // Against the fixed mount the optical axis turned by the pan and the tilt.
    EXPECT_GT(RotationAngleBetween(b[i].world_from_camera.rotation, fixed[i].world_from_camera.rotation), 0.29) << i;
  }
  // A log that ends before the last image is an error naming the image.
  const fs::path short_log = PanTiltMission(
      "PanTilt.Short", [](double) { return Eigen::Vector2d::Zero(); }, t0, t1 - 2.5);
  testing::ExpectErrorAt([&] { Ingest(short_log, short_log.parent_path() / "out", false); },
                         testing::At(short_log / "images" / "index.csv", static_cast<long>(index.size())),
                         "outside the pan/tilt log's span");
}

}  // namespace
}  // namespace seamap

namespace seamap {
namespace {

// The same logs in the other formats a mission may name (DVL and attitude as
// CSV, USBL as NMEA GGA), with a per-sensor time offset: the same solution.
TEST(RawNav, CsvAndNmeaFormsAndTimeOffsetsGiveTheSameSolution) {
  const fs::path m = CopyTinyMission("RawNav.Formats");
  const fs::path raw = m / "nav" / "raw";
  {  // DVL: ship-frame bottom track -> vehicle-axes velocity over ground; times written 2 s late.
    Pd0Reader reader(raw / "dvl.pd0");
    Pd0Ensemble e;
    std::ofstream out(raw / "dvl.csv");
    out << "time_s,vx_mps,vy_mps,vz_mps,altitude_m\n";
    while (reader.Next(&e)) {
      const auto& v = e.bottom_track.velocity_mmps;
      const double range = e.bottom_track.range_cm[0] / 100.0 * std::cos(M_PI / 6);
      out << FormatFixed(e.TimeS() + 2.0, 6) << ',' << -v[1] / 1000.0 << ',' << -v[0] / 1000.0 << ',' << v[2] / 1000.0
          << ',' << range << '\n';
    }
  }
  {  // Attitude: PASHR degrees -> CSV radians.
    NmeaReader reader(raw / "attitude.nmea");
    NmeaRecord r;
    std::ofstream out(raw / "attitude.csv");
    out << "time_s,roll_rad,pitch_rad,heading_rad\n";
    const double deg = M_PI / 180;
    while (reader.Next(&r)) {
      if (r.sentence != NmeaSentence::kPashr) continue;
      out << FormatFixed(r.time_s, 6) << ',' << FormatNumber(r.roll_deg * deg) << ',' << FormatNumber(r.pitch_deg * deg)
          << ',' << FormatNumber(r.heading_deg * deg) << '\n';
    }
  }
  {  // USBL: CSV -> NMEA GGA sentences (with a ZDA for the date).
    const auto fixes = ReadFixesCsv(m / "nav" / "usbl.csv");
    std::ofstream out(m / "nav" / "usbl.nmea");
    auto line = [&](const std::string& body) { out << NmeaWithChecksum(body) << "\r\n"; };
    auto hms = [](double t) {
      const double tod = std::fmod(t, 86400.0);
      char buf[16];
      std::snprintf(buf, sizeof buf, "%02d%02d%06.3f", static_cast<int>(tod / 3600),
                    static_cast<int>(std::fmod(tod, 3600) / 60), std::fmod(tod, 60.0));
      return std::string(buf);
    };
    line("$GPZDA," + hms(fixes.front().time_s - 1) + ",01,05,2024,00,00");
    for (const FixRecord& f : fixes) {
      auto angle = [](double v, int digits, char pos, char neg) {
        const double a = std::abs(v);
        const int d = static_cast<int>(a);
        char buf[32];
        std::snprintf(buf, sizeof buf, "%0*d%011.8f,%c", digits, d, (a - d) * 60, v >= 0 ? pos : neg);
        return std::string(buf);
      };
      line("$GPGGA," + hms(f.time_s) + "," + angle(f.latitude_deg, 2, 'N', 'S') + "," +
           angle(f.longitude_deg, 3, 'E', 'W') + ",1,08,1.0,0.0,M,,M,,");
    }
  }
  std::vector<std::string> lines = ReadLines(m / "mission.yaml");
  std::vector<std::string> edited;
  for (const std::string& l : lines) {
    if (l.find("fixes: nav/usbl.csv") != std::string::npos) continue;
    if (l.find("type: dvl") != std::string::npos) {
      edited.push_back(
          "    - {type: dvl, format: csv, path: nav/raw/dvl.csv, xyz_m: [0.3, 0, 0.4], time_offset_s: -2}");
    } else if (l.find("type: attitude") != std::string::npos) {
      edited.push_back("    - {type: attitude, format: csv, path: nav/raw/attitude.csv}");
      edited.push_back("    - {type: fix, format: nmea, path: nav/usbl.nmea, sigma_h_m: 1.5}");
    } else {
      edited.push_back(l);
    }
  }
  WriteLines(m / "mission.yaml", edited);
  const fs::path dir = m.parent_path();
  Ingest(m, dir / "formats");
  Ingest(TinySurvey(), dir / "original");
  const auto a = ReadPosePriors(Workspace(dir / "formats").Ingest().PosePriors().string());
  const auto b = ReadPosePriors(Workspace(dir / "original").Ingest().PosePriors().string());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((a[i].position_ned_m - b[i].position_ned_m).norm(), 0.01) << i;
    EXPECT_NEAR(std::sqrt(a[i].covariance(0, 0)), std::sqrt(b[i].covariance(0, 0)), 0.01) << i;
  }
  const nlohmann::json d = Diagnostics(dir / "formats");
  EXPECT_EQ(d["fixes"]["tested"], Diagnostics(dir / "original")["fixes"]["tested"]);
  EXPECT_EQ(SensorReport(d, "fix")["format"], "nmea");
}

}  // namespace
}  // namespace seamap
