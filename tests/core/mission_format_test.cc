// Every error path of the mission input format names the file, the line and
// what was expected.
#include <gtest/gtest.h>


#include "seamap/core/error.h"
#include "seamap/formats/mission.h"
#include "support/test_support.h"

namespace seamap {
namespace {

using testing::At;
using testing::ExpectErrorAt;

fs::path Write(const fs::path& dir, const std::string& name, const std::string& text) {
  return testing::WriteText(dir, name, text);
}

// Line 0: the message names the file without a line.
void ExpectError(const std::function<void()>& f, const fs::path& file, long line, const std::string& fragment) {
  ExpectErrorAt(f, line > 0 ? At(file, line) : file.string() + ":", fragment);
}

const char* kNavHeader = "time_s,latitude_deg,longitude_deg,depth_m,altitude_m,roll_rad,pitch_rad,heading_rad\n";

TEST(MissionFormat, NavCsvErrors) {
  const fs::path d = testing::FreshDir("MissionFormat.Nav");
  const std::string ok1 = "10.0,-43.0,147.9,30,2,0,0,0\n", ok2 = "10.1,-43.0,147.9,30,2,0,0,0\n";
  ExpectError([&] { ReadNavCsv(Write(d, "a.csv", std::string(kNavHeader) + ok2 + ok1)); }, d / "a.csv", 3,
              "is before the previous record");
  ExpectError([&] { ReadNavCsv(Write(d, "b.csv", std::string(kNavHeader) + ok1 + ok1)); }, d / "b.csv", 3,
              "duplicate time_s");
  ExpectError([&] { ReadNavCsv(Write(d, "c.csv", std::string(kNavHeader) + ok1 + "10.1,-43.0,147.9,nan,2,0,0,0\n")); },
              d / "c.csv", 3, "column 'depth_m': expected a finite number");
  ExpectError([&] { ReadNavCsv(Write(d, "d.csv", std::string(kNavHeader) + ok1 + "10.1,-43.0,147.9,30,2,0,0,inf\n")); },
              d / "d.csv", 3, "column 'heading_rad': expected a finite number");
  ExpectError([&] { ReadNavCsv(Write(d, "e.csv", "time_s,latitude_deg,longitude_deg,depth_m\n" + ok1)); }, d / "e.csv",
              1, "missing required column 'roll_rad'");
  ExpectError([&] { ReadNavCsv(Write(d, "f.csv", std::string(kNavHeader) + ok1 + "10.1,-43.0,147.9,30,2,0,0,95\n")); },
              d / "f.csv", 3, "degrees given by mistake");
  ExpectError([&] { ReadNavCsv(Write(d, "g.csv", std::string(kNavHeader) + ok1 + "10.1,-93.0,147.9,30,2,0,0,0\n")); },
              d / "g.csv", 3, "latitude_deg -93 outside");
  ExpectError([&] { ReadNavCsv(Write(d, "h.csv", std::string(kNavHeader) + ok1)); }, d / "h.csv", 0,
              "at least 2 navigation records");
  ExpectError([&] { ReadNavCsv(Write(d, "i.csv", std::string(kNavHeader) + ok1 + "10.1,-43.0,147.9\n")); }, d / "i.csv",
              3, "expected 8 fields");
  const auto nav = ReadNavCsv(Write(d, "ok.csv", std::string(kNavHeader) + ok1 + ok2));
  EXPECT_EQ(nav.size(), 2u);
  EXPECT_FALSE(nav[0].velocity_body_mps.has_value());
}

TEST(MissionFormat, IndexAndFixesErrors) {
  const fs::path d = testing::FreshDir("MissionFormat.Index");
  ExpectError([&] { ReadImageIndex(Write(d, "a.csv", "time_s,left,right\n1,l1.png,r1.png\n1,l2.png,r2.png\n")); },
              d / "a.csv", 3, "duplicate time_s");
  ExpectError([&] { ReadImageIndex(Write(d, "b.csv", "time_s,left,right\n1,l1.png,r1.png\n2,l1.png,r2.png\n")); },
              d / "b.csv", 3, "'l1.png' is listed twice");
  ExpectError([&] { ReadImageIndex(Write(d, "c.csv", "time_s,left\n1,l1.png\n")); }, d / "c.csv", 1,
              "missing required column 'right'");
  ExpectError([&] { ReadImageIndex(Write(d, "e.csv", "time_s,left,right\n")); }, d / "e.csv", 1,
              "at least one image pair");
  ExpectError([&] { ReadFixesCsv(Write(d, "f.csv", "time_s,latitude_deg,longitude_deg,sigma_h_m\n1,-43,147,0\n")); },
              d / "f.csv", 2, "sigma_h_m 0: expected a positive");
  const auto fixes = ReadFixesCsv(Write(d, "g.csv", "time_s,latitude_deg,longitude_deg,depth_m,sigma_h_m\n1,-43,147,,1.5\n"));
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_TRUE(std::isnan(fixes[0].depth_m));
}

TEST(MissionFormat, MissionYamlErrorsAndRoundTrip) {
  const fs::path d = testing::FreshDir("MissionFormat.Yaml");
  const std::string good =
      "format_version: 1\nname: m\norigin: {latitude_deg: -43.0723, longitude_deg: 147.9455}\n"
      "camera:\n  calibration: calib/stereo.yaml\n  index: images/index.csv\n"
      "  vehicle_T_camera: {xyz_m: [0.6, 0.0, 0.3], rpy_rad: [0.0, 0.0, 1.5707963]}\n"
      "navigation:\n  solution: nav/nav.csv\n  fixes: nav/usbl.csv\n"
      "  sigma: {velocity_mps: 0.01, heading_rad: 0.005, roll_pitch_rad: 0.002, depth_m: 0.02}\n";
  const MissionDescription m = ReadMissionYaml(Write(d, "mission.yaml", good));
  EXPECT_EQ(m.calibration, d / "calib/stereo.yaml");
  EXPECT_DOUBLE_EQ(m.camera_rpy_rad.z(), 1.5707963);
  ASSERT_TRUE(m.fixes.has_value());
  EXPECT_DOUBLE_EQ(m.sigma.heading_rad, 0.005);
  WriteMissionYaml(m, d / "copy.yaml");
  const MissionDescription back = ReadMissionYaml(d / "copy.yaml");
  EXPECT_EQ(back.index, m.index);
  EXPECT_TRUE(back.camera_xyz_m.isApprox(m.camera_xyz_m));

  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  ExpectError([&] { ReadMissionYaml(Write(d, "v.yaml", replaced("format_version: 1", "format_version: 2"))); },
              d / "v.yaml", 1, "this seamap reads mission format version 1");
  ExpectError([&] { ReadMissionYaml(Write(d, "o.yaml", replaced("latitude_deg: -43.0723", "latitude_deg: abc"))); },
              d / "o.yaml", 3, "key 'origin.latitude_deg': expected a finite number");
  ExpectError([&] { ReadMissionYaml(Write(d, "c.yaml", replaced("  index: images/index.csv\n", ""))); }, d / "c.yaml",
              5, "missing required key 'camera.index'");
  ExpectError([&] { ReadMissionYaml(Write(d, "x.yaml", replaced("[0.6, 0.0, 0.3]", "[0.6, 0.0]"))); }, d / "x.yaml", 7,
              "camera.vehicle_T_camera.xyz_m': expected a list of 3 numbers");
  ExpectError([&] { ReadMissionYaml(Write(d, "s.yaml", replaced("depth_m: 0.02", "depth_m: -1"))); }, d / "s.yaml", 11,
              "navigation.sigma.depth_m: expected a positive value");
  ExpectError([&] { ReadMissionYaml(Write(d, "y.yaml", "format_version: [1\n")); }, d / "y.yaml", 0, "invalid YAML");
  EXPECT_THROW(ReadMissionYaml(d / "absent.yaml"), IoError);
}

TEST(MissionFormat, RawSensorsAndPanTiltRoundTripAndErrors) {
  const fs::path d = testing::FreshDir("MissionFormat.Sensors");
  const std::string good =
      "format_version: 1\nname: m\norigin: {latitude_deg: -43.0723, longitude_deg: 147.9455}\n"
      "camera:\n  calibration: calib/stereo.yaml\n  index: images/index.csv\n"
      "  pan_tilt:\n    log: nav/pt.csv\n"
      "    vehicle_T_pan: {xyz_m: [0.5, 0, -1.2], rpy_rad: [0, 0, 0]}\n"
      "    pan_T_tilt: {xyz_m: [0, 0, -0.1], rpy_rad: [0, 0, 0]}\n"
      "    tilt_T_camera: {xyz_m: [0.05, 0.06, 0], rpy_rad: [0, 0, 1.5707963]}\n"
      "    time_offset_s: 0.25\n"
      "navigation:\n  sensors:\n"
      "    - {type: dvl, format: pd0, path: raw/dvl.pd0, xyz_m: [0.3, 0, 0.4], rpy_rad: [0, 0, 0.7854]}\n"
      "    - {type: attitude, format: nmea, path: raw/ins.nmea, time_offset_s: -0.5}\n"
      "    - {type: depth, format: csv, path: raw/depth.csv}\n"
      "    - {type: fix, format: nmea, path: raw/gps.nmea, sigma_h_m: 2.5}\n"
      "  initial_position: {latitude_deg: -43.07, longitude_deg: 147.94}\n"
      "  sigma: {heading_rad: 0.01, heading_noise_rad: 0.003, dvl_scale: 0.002}\n";
  const MissionDescription m = ReadMissionYaml(Write(d, "mission.yaml", good));
  ASSERT_EQ(m.sensors.size(), 4u);
  EXPECT_TRUE(m.nav_solution.empty());
  EXPECT_EQ(m.sensors[0].type, NavSensorType::kDvl);
  EXPECT_EQ(m.sensors[0].path, d / "raw/dvl.pd0");
  EXPECT_DOUBLE_EQ(m.sensors[0].rpy_rad.z(), 0.7854);
  EXPECT_DOUBLE_EQ(m.sensors[1].time_offset_s, -0.5);
  EXPECT_DOUBLE_EQ(m.sensors[3].sigma_h_m, 2.5);
  ASSERT_TRUE(m.initial_position.has_value());
  EXPECT_DOUBLE_EQ(m.sigma.dvl_scale, 0.002);
  ASSERT_TRUE(m.pan_tilt.has_value());
  EXPECT_DOUBLE_EQ(m.pan_tilt->time_offset_s, 0.25);
  // At zero joint angles the chain is the rig's fixed mount.
  EXPECT_TRUE(m.VehicleFromCamera().translation.isApprox(Eigen::Vector3d(0.55, 0.06, -1.3)));
  WriteMissionYaml(m, d / "copy.yaml");
  const MissionDescription back = ReadMissionYaml(d / "copy.yaml");
  ASSERT_EQ(back.sensors.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.sensors[i].type, m.sensors[i].type);
    EXPECT_EQ(back.sensors[i].format, m.sensors[i].format);
    EXPECT_EQ(back.sensors[i].path, m.sensors[i].path);
    EXPECT_TRUE(back.sensors[i].xyz_m.isApprox(m.sensors[i].xyz_m));
    EXPECT_TRUE(back.sensors[i].rpy_rad.isApprox(m.sensors[i].rpy_rad));
    EXPECT_DOUBLE_EQ(back.sensors[i].time_offset_s, m.sensors[i].time_offset_s);
  }
  ASSERT_TRUE(back.pan_tilt.has_value());
  const Rigid3 a = m.pan_tilt->VehicleFromCamera(0.3, -0.2), b = back.pan_tilt->VehicleFromCamera(0.3, -0.2);
  EXPECT_LT((a.translation - b.translation).norm(), 1e-9);
  EXPECT_LT(RotationAngleBetween(a.rotation, b.rotation), 1e-9);

  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  ExpectError([&] { ReadMissionYaml(Write(d, "f.yaml", replaced("format: pd0, path: raw/dvl", "format: nmea, path: raw/dvl"))); },
              d / "f.yaml", 15, "navigation.sensors[0].format 'nmea': a dvl sensor reads pd0, csv");
  ExpectError([&] { ReadMissionYaml(Write(d, "k.yaml", replaced("time_offset_s: -0.5", "time_ofset_s: -0.5"))); },
              d / "k.yaml", 16, "navigation.sensors[1]: unknown key 'time_ofset_s'");
  ExpectError([&] { ReadMissionYaml(Write(d, "n.yaml", replaced(", sigma_h_m: 2.5", ""))); }, d / "n.yaml", 18,
              "an NMEA fix sensor needs sigma_h_m");
  ExpectError([&] { ReadMissionYaml(Write(d, "a.yaml", replaced("    - {type: attitude, format: nmea, path: raw/ins.nmea, time_offset_s: -0.5}\n", ""))); },
              d / "a.yaml", 15, "expected at least a dvl and an attitude sensor");
  ExpectError([&] { ReadMissionYaml(Write(d, "p.yaml", replaced("    pan_T_tilt: {xyz_m: [0, 0, -0.1], rpy_rad: [0, 0, 0]}\n", ""))); },
              d / "p.yaml", 8, "missing required key 'camera.pan_tilt.pan_T_tilt'");
  ExpectError([&] { ReadMissionYaml(Write(d, "s.yaml", replaced("  sensors:\n", "  sensorz:\n"))); }, d / "s.yaml", 14,
              "unknown key 'navigation.sensorz' (expected one of: fixes, initial_position, sensors, sigma, solution)");
  ExpectError([&] { ReadMissionYaml(Write(d, "c.yaml", replaced("  pan_tilt:\n", "  pan_tlt:\n"))); }, d / "c.yaml", 7,
              "unknown key 'camera.pan_tlt'");
}

TEST(MissionFormat, CameraRingRoundTripAndErrors) {
  const fs::path d = testing::FreshDir("MissionFormat.Ring");
  const std::string good =
      "format_version: 1\nname: m\norigin: {latitude_deg: -43.0723, longitude_deg: 147.9455}\n"
      "camera:\n  calibration: calib/stereo.yaml\n  index: images/index.csv\n"
      "  vehicle_T_camera: {xyz_m: [0.5, 0, 0.2], rpy_rad: [0, 0, -1.5707963]}\n"
      "camera_ring:\n  calibration: calib/ring.yaml\n  index: images/ring.csv\n"
      "  vehicle_T_ring: {xyz_m: [0.5, 0, 0.3], rpy_rad: [0, 0, 0.1]}\n"
      "navigation:\n  solution: nav/nav.csv\n";
  const MissionDescription m = ReadMissionYaml(Write(d, "mission.yaml", good));
  ASSERT_TRUE(m.ring.has_value());
  EXPECT_EQ(m.ring->calibration, d / "calib/ring.yaml");
  EXPECT_EQ(m.ring->index, d / "images/ring.csv");
  EXPECT_TRUE(m.ring->vehicle_T_ring.translation.isApprox(Eigen::Vector3d(0.5, 0, 0.3)));
  WriteMissionYaml(m, d / "copy.yaml");
  const MissionDescription back = ReadMissionYaml(d / "copy.yaml");
  ASSERT_TRUE(back.ring.has_value());
  EXPECT_EQ(back.ring->index, m.ring->index);
  EXPECT_LT(RotationAngleBetween(back.ring->vehicle_T_ring.rotation, m.ring->vehicle_T_ring.rotation), 1e-9);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  ExpectError([&] { ReadMissionYaml(Write(d, "k.yaml", replaced("  index: images/ring.csv", "  indx: images/ring.csv"))); },
              d / "k.yaml", 10, "unknown key 'camera_ring.indx'");
  ExpectError([&] { ReadMissionYaml(Write(d, "v.yaml", replaced("  vehicle_T_ring: {xyz_m: [0.5, 0, 0.3], rpy_rad: [0, 0, 0.1]}\n", ""))); },
              d / "v.yaml", 9, "missing required key 'camera_ring.vehicle_T_ring'");

  // The ring's index: one cam column per camera, times increasing.
  testing::WriteLines(d / "ring.csv", {"time_s,cam0,cam1", "1.0,a0.png,a1.png", "2.0,b0.png,b1.png"});
  const auto rows = ReadRingIndex(d / "ring.csv", 2);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].images[1], "b1.png");
  ExpectError([&] { ReadRingIndex(d / "ring.csv", 3); }, d / "ring.csv", 1, "cam2");
  testing::WriteLines(d / "dup.csv", {"time_s,cam0,cam1", "1.0,a0.png,a1.png", "2.0,b0.png,a1.png"});
  ExpectError([&] { ReadRingIndex(d / "dup.csv", 2); }, d / "dup.csv", 3, "listed twice");
}

}  // namespace
}  // namespace seamap

