#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "seamap/core/error.h"
#include "seamap/camera/stereo_rig.h"
#include "seamap/formats/acfr.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rotation.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(Workspace, LaysOutProductsAndWork) {
  const Workspace ws("/tmp/x/../run");
  EXPECT_EQ(ws.root(), fs::path("/tmp/run"));
  EXPECT_EQ(ws.Products().TrajectoryCsv(), fs::path("/tmp/run/products/trajectory.csv"));
  EXPECT_EQ(ws.Ingest().PosePriors(), fs::path("/tmp/run/work/ingest/pose_priors.csv"));
}

TEST(Formats, ImageListRoundTripAndMagic) {
  const fs::path dir = testing::FreshDir("Formats.ImageList");
  std::vector<ImagePair> pairs = {{0, 1.5, "/a/l0.png", "/a/r0.png", {}}, {1, 2.5, "/a/l1.png", "/a/r1.png", {}}};
  const Rigid3 mount(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())),
                     Eigen::Vector3d(0.5, -0.1, 0.25));
  pairs[1].vehicle_from_camera = mount;  // a pan/tilt pair
  WriteImageList(pairs, (dir / "images.csv").string());
  const auto back = ReadImageList((dir / "images.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].right, "/a/r1.png");
  EXPECT_DOUBLE_EQ(back[1].time_s, 2.5);
  EXPECT_FALSE(back[0].vehicle_from_camera.has_value());
  ASSERT_TRUE(back[1].vehicle_from_camera.has_value());
  EXPECT_LT((back[1].vehicle_from_camera->translation - mount.translation).norm(), 1e-15);
  EXPECT_LT(RotationAngleBetween(back[1].vehicle_from_camera->rotation, mount.rotation), 1e-12);
  const Rigid3 rig = Rigid3::Identity();
  EXPECT_EQ(&back[0].VehicleFromCamera(rig), &rig);
  std::ofstream(dir / "bad.csv") << "index,time_s,left,right\n0,1,a,b\n";
  EXPECT_THROW(ReadImageList((dir / "bad.csv").string()), FormatError);
  std::ofstream(dir / "v3.csv") << "# seamap images v3\nindex,time_s,left,right\n";
  EXPECT_THROW(ReadImageList((dir / "v3.csv").string()), FormatError);
}

TEST(Formats, CameraRingAndItsImageListRoundTrip) {
  const fs::path dir = testing::FreshDir("Formats.Ring");
  std::vector<RingCamera> ring(3);
  for (size_t i = 0; i < ring.size(); ++i) {
    ring[i].camera.width = 640;
    ring[i].camera.height = 480;
    ring[i].camera.fx = ring[i].camera.fy = 500 + static_cast<double>(i);
    ring[i].camera.cx = 320;
    ring[i].camera.cy = 240;
    ring[i].camera.distortion = {-0.05, 0.01, 0.001, -0.001, 0.0};
    ring[i].rig_from_camera =
        Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * static_cast<double>(i), Eigen::Vector3d::UnitZ())),
               Eigen::Vector3d(0.1, 0.2 * static_cast<double>(i), 0.3));
  }
  WriteCameraRingYaml(ring, (dir / "ring.yaml").string());
  const auto back = ReadCameraRingYaml((dir / "ring.yaml").string());
  ASSERT_EQ(back.size(), 3u);
  EXPECT_DOUBLE_EQ(back[2].camera.fx, 502);
  EXPECT_DOUBLE_EQ(back[1].camera.distortion[2], 0.001);
  EXPECT_LT((back[2].rig_from_camera.translation - ring[2].rig_from_camera.translation).norm(), 1e-12);
  EXPECT_LT(RotationAngleBetween(back[2].rig_from_camera.rotation, ring[2].rig_from_camera.rotation), 1e-12);
  // A transform that is not rigid names its key.
  {
    cv::FileStorage fs((dir / "bad.yaml").string(), cv::FileStorage::WRITE);
    fs << "camera_count" << 1 << "camera_0_width" << 640 << "camera_0_height" << 480;
    fs << "camera_0_K" << CameraMatrixCv(ring[0].camera) << "camera_0_D" << DistortionCv(ring[0].camera);
    fs << "camera_0_rig_T_camera" << cv::Mat(cv::Mat::eye(4, 4, CV_64F) * 2.0);
  }
  try {
    ReadCameraRingYaml((dir / "bad.yaml").string());
    ADD_FAILURE() << "a scaled transform was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera_0_rig_T_camera"), std::string::npos) << e.what();
  }
  // The ring's images per stereo pair.
  const std::vector<RingFrame> frames = {{0, 1.5, {"/a/c0.png", "/a/c1.png", "/a/c2.png"}},
                                         {1, 2.5, {"/b/c0.png", "/b/c1.png", "/b/c2.png"}}};
  WriteRingImageList(frames, (dir / "ring_images.csv").string());
  const auto listed = ReadRingImageList((dir / "ring_images.csv").string());
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[1].images[2], "/b/c2.png");
  EXPECT_DOUBLE_EQ(listed[1].time_s, 2.5);
  // No ring: no cameras, no rows, still readable.
  WriteCameraRingYaml({}, (dir / "none.yaml").string());
  EXPECT_TRUE(ReadCameraRingYaml((dir / "none.yaml").string()).empty());
  WriteRingImageList({}, (dir / "none.csv").string());
  EXPECT_TRUE(ReadRingImageList((dir / "none.csv").string()).empty());
}

TEST(Formats, PosePriorsRoundTrip) {
  const fs::path dir = testing::FreshDir("Formats.PosePriors");
  PosePrior p;
  p.index = 0;
  p.time_s = 1714521603.037;
  p.position_ned_m = {1.25, -3.5, 28.125};
  p.rpy_rad = {0.01, -0.02, 2.9};
  p.altitude_m = 2.05;
  Matrix6d a = Matrix6d::Random();
  p.covariance = a * a.transpose();
  PosePrior q = p;
  q.index = 1;
  q.has_prior = false;
  q.altitude_m = std::nan("");
  WritePosePriors({p, q}, (dir / "pose_priors.csv").string());
  const auto back = ReadPosePriors((dir / "pose_priors.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[0].time_s, p.time_s);
  EXPECT_TRUE(back[0].position_ned_m.isApprox(p.position_ned_m, 1e-15));
  EXPECT_TRUE(back[0].covariance.isApprox(p.covariance, 1e-15));
  EXPECT_FALSE(back[1].has_prior);
  EXPECT_TRUE(std::isnan(back[1].altitude_m));
}

TEST(Formats, TrajectoryCsvAndGeojson) {
  const fs::path dir = testing::FreshDir("Formats.Trajectory");
  TrajectoryRow r;
  r.time_s = 100.25;
  r.left = "l.png";
  r.has_geodetic = true;
  r.latitude_deg = -43.07;
  r.longitude_deg = 147.94;
  r.has_vehicle = true;
  r.position_ned_m = {1, 2, 30};
  r.rpy_rad = {0.1, 0.2, 0.3};
  r.has_camera = true;
  r.world_from_camera = Rigid3(RotationFromRollPitchHeading(0.1, 0.2, 0.3), Eigen::Vector3d(1.5, 2.5, 30.2));
  r.sigma << 1, 1, 0.02, 0.002, 0.002, 0.01;
  TrajectoryRow camera_only;
  camera_only.time_s = 101;
  camera_only.left = "m.png";
  WriteTrajectoryCsv({r, camera_only}, (dir / "t.csv").string());
  const auto back = ReadTrajectoryCsv((dir / "t.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_NEAR(back[0].latitude_deg, -43.07, 1e-10);
  EXPECT_TRUE(back[0].world_from_camera.translation.isApprox(r.world_from_camera.translation, 1e-9));
  EXPECT_LT(RotationAngleBetween(back[0].world_from_camera.rotation, r.world_from_camera.rotation), 1e-9);
  EXPECT_NEAR(back[0].sigma[5], 0.01, 1e-12);
  EXPECT_FALSE(back[1].has_camera);
  EXPECT_FALSE(back[1].has_geodetic);
  EXPECT_TRUE(std::isnan(back[1].sigma[0]));

  WriteTrajectoryGeojson({r, camera_only}, "demo", (dir / "t.geojson").string());
  const auto j = nlohmann::json::parse(ReadTextFile(dir / "t.geojson"));
  EXPECT_EQ(j["type"], "FeatureCollection");
  ASSERT_EQ(j["features"].size(), 2u);  // the track + one point (the camera-only row has no position)
  EXPECT_EQ(j["features"][0]["geometry"]["type"], "LineString");
  EXPECT_DOUBLE_EQ(j["features"][1]["geometry"]["coordinates"][0], 147.94);  // GeoJSON: lon, lat, elevation
  EXPECT_DOUBLE_EQ(j["features"][1]["geometry"]["coordinates"][2], -30.0);
}

TEST(Formats, MissionInfoAndRigRoundTrip) {
  const fs::path dir = testing::FreshDir("Formats.MissionInfo");
  MissionInfo info;
  info.name = "m";
  info.source = MissionSource::kAcfr;
  info.input_path = "/data/m";
  info.origin = {37.54, 137.9383333333300072, 0.0};
  info.utm = UtmZoneOf(37.54, 137.93);
  WriteMissionInfo(info, (dir / "mission_info.yaml").string());
  const MissionInfo back = ReadMissionInfo((dir / "mission_info.yaml").string());
  EXPECT_EQ(back.source, MissionSource::kAcfr);
  EXPECT_DOUBLE_EQ(back.origin.longitude_deg, info.origin.longitude_deg);
  EXPECT_EQ(back.utm.Epsg(), 32653);
  std::ofstream(dir / "bad.yaml") << "seamap_format: mission_info\nformat_version: 9\n";
  EXPECT_THROW(ReadMissionInfo((dir / "bad.yaml").string()), FormatError);

  RigFile rig;
  rig.stereo.left.width = rig.stereo.right.width = 320;
  rig.stereo.left.height = rig.stereo.right.height = 240;
  rig.stereo.left.fx = rig.stereo.left.fy = rig.stereo.right.fx = rig.stereo.right.fy = 300;
  rig.stereo.right_from_left = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.1, 0, 0));
  rig.vehicle_from_camera = Rigid3(RotationFromRollPitchHeading(0, 0, M_PI / 2), Eigen::Vector3d(0.5, 0, 0.2));
  WriteRigFile(rig, (dir / "rig.yaml").string());
  const RigFile rb = ReadRigFile((dir / "rig.yaml").string());
  EXPECT_TRUE(rb.vehicle_from_camera.translation.isApprox(rig.vehicle_from_camera.translation));
  EXPECT_LT(RotationAngleBetween(rb.vehicle_from_camera.rotation, rig.vehicle_from_camera.rotation), 1e-12);
  EXPECT_NEAR(rb.stereo.BaselineM(), 0.1, 1e-12);
}

TEST(Formats, ManifestDescribesInputs) {
  const fs::path dir = testing::FreshDir("Formats.Manifest");
  std::ofstream(dir / "in.txt") << "hello";
  StageManifest m;
  m.stage = "demo";
  m.inputs = {dir / "in.txt", dir, dir / "absent"};
  m.options = {{"k", 1}};
  WriteStageManifest(m, dir / "manifest.json");
  const auto j = nlohmann::json::parse(ReadTextFile(dir / "manifest.json"));
  EXPECT_EQ(j["stage"], "demo");
  EXPECT_EQ(j["inputs"][0]["bytes"], 5);
  EXPECT_EQ(j["inputs"][0]["fnv1a64"], "a430d84680aabd0b");  // FNV-1a 64 of "hello"
  EXPECT_TRUE(j["inputs"][2]["missing"].get<bool>());
  EXPECT_EQ(j["options"]["k"], 1);
}

TEST(Formats, AcfrRoundTrip) {
  const fs::path dir = testing::FreshDir("Formats.Acfr");
  AcfrStereoPoseFile f;
  f.origin = {-43.0723, 147.9455, 0};
  AcfrStereoPose p;
  p.id = 8;
  p.time_s = 1442534994.584;
  p.latitude_deg = -43.07;
  p.longitude_deg = 147.95;
  p.position_ned_m = {-1.5, 2.25, 30.125};
  p.xyz_euler_rad = {-0.12, -0.0077, -3.131};
  p.left = "l.png";
  p.right = "r.png";
  p.altitude_m = 2.0;
  p.bounding_radius_m = 1.2;
  p.crossover = true;
  f.poses = {p};
  WriteAcfrStereoPoses(f, (dir / "stereo_pose_est.data").string());
  const AcfrStereoPoseFile back = ReadAcfrStereoPoses((dir / "stereo_pose_est.data").string());
  ASSERT_EQ(back.poses.size(), 1u);
  EXPECT_EQ(back.poses[0].id, 8);
  EXPECT_TRUE(back.poses[0].xyz_euler_rad.isApprox(p.xyz_euler_rad, 1e-12));
  EXPECT_TRUE(back.poses[0].crossover);
  EXPECT_DOUBLE_EQ(back.origin.latitude_deg, -43.0723);
  std::ofstream(dir / "short.data") << "ORIGIN_LATITUDE 1\nORIGIN_LONGITUDE 2\n1 2 3\n";
  try {
    ReadAcfrStereoPoses((dir / "short.data").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("short.data:3: expected 15"), std::string::npos) << e.what();
  }
}

TEST(AtomicOutputs, TrailingSeparatorsAndFailuresLeaveNoTrace) {
  const fs::path dir = testing::FreshDir("AtomicOutputs");
  {
    StagingDir staging(dir.string() + "/stage/");
    WriteFileAtomic(staging.path() / "a.txt", "a");
    staging.Commit();
  }
  EXPECT_EQ(ReadTextFile(dir / "stage" / "a.txt"), "a");
  {
    StagingDir staging(dir / "stage");  // replaces the earlier version
    WriteFileAtomic(staging.path() / "b.txt", "b");
    staging.Commit();
  }
  EXPECT_FALSE(fs::exists(dir / "stage" / "a.txt"));
  EXPECT_TRUE(fs::exists(dir / "stage" / "b.txt"));
  {
    StagingDir abandoned(dir / "never");
    AtomicFile file(dir / "never.txt");
    file.stream() << "x";
  }
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path().filename() != "stage";
  EXPECT_EQ(entries, 0) << "an uncommitted output left files behind";
  EXPECT_EQ(NormalizedPath("/tmp/a/../b/"), fs::path("/tmp/b"));
  EXPECT_EQ(Workspace("/tmp/run/").Products().TrajectoryCsv(), fs::path("/tmp/run/products/trajectory.csv"));
}

TEST(Formats, FixesRoundTripWithInnovations) {
  const fs::path dir = testing::FreshDir("Formats.Fixes");
  PositionFix a;
  a.time_s = 1714521613.1;
  a.position_ned_m = {1.25, -0.5, std::nan("")};
  a.sigma_h_m = 1.5;
  a.innovation_ne_m = {0.75, -1.125};
  a.mahalanobis2 = 2.5;
  PositionFix b = a;
  b.accepted = false;
  b.innovation_ne_m.setConstant(std::nan(""));
  b.mahalanobis2 = std::nan("");
  WriteFixes({a, b}, (dir / "fixes.csv").string());
  const auto back = ReadFixes((dir / "fixes.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(std::isnan(back[0].position_ned_m.z()));
  EXPECT_DOUBLE_EQ(back[0].innovation_ne_m.y(), -1.125);
  EXPECT_DOUBLE_EQ(back[0].mahalanobis2, 2.5);
  EXPECT_FALSE(back[1].accepted);
  EXPECT_TRUE(std::isnan(back[1].mahalanobis2));
  std::ofstream(dir / "v1.csv") << "# seamap fixes v1\ntime_s,north_m,east_m,depth_m,sigma_h_m,accepted\n";
  EXPECT_THROW(ReadFixes((dir / "v1.csv").string()), FormatError);
}

TEST(DenseCloudFile, RoundTripAndRejections) {
  const fs::path dir = testing::FreshDir("Formats.DenseCloud");
  DenseCloud c;
  c.offset_m = Eigen::Vector3d(576000, 5230000, 0);
  for (int i = 0; i < 100; ++i) {
    c.xyz.emplace_back(100.25f + i, 200.5f - i, -30.125f + 0.001f * i);
    c.rgb.push_back({static_cast<uint8_t>(i), 7, 250});
    c.sigma_m.push_back(0.01f + 0.0001f * i);
    c.sigma_pose_m.push_back(0.002f);
    c.pair.push_back(i / 10);
  }
  const std::string ply = (dir / "c.ply").string(), json = (dir / "c.json").string();
  WriteDenseCloud(c, {{"epsg", 32755}}, ply, json);
  nlohmann::json info;
  const DenseCloud r = ReadDenseCloud(ply, json, &info);
  EXPECT_EQ(info["epsg"], 32755);
  EXPECT_EQ(info["points"], 100);
  EXPECT_EQ(r.offset_m, c.offset_m);
  EXPECT_EQ(r.xyz, c.xyz);
  EXPECT_EQ(r.rgb, c.rgb);
  EXPECT_EQ(r.sigma_m, c.sigma_m);
  EXPECT_EQ(r.sigma_pose_m, c.sigma_pose_m);
  EXPECT_EQ(r.pair, c.pair);
  // A plain PLY reader sees x y z red green blue (PCL's own reader here).
  const std::vector<Eigen::Vector3d> points = ReadPointFile(ply);
  ASSERT_EQ(points.size(), 100u);
  EXPECT_NEAR(points[3].x(), 103.25, 1e-5);
  // Wrong version, a count that disagrees, a missing property.
  nlohmann::json bad = nlohmann::json::parse(ReadTextFile(json));
  bad["version"] = 99;
  testing::WriteText(dir, "v99.json", bad.dump());
  EXPECT_THROW(ReadDenseCloud(ply, (dir / "v99.json").string()), FormatError);
  bad["version"] = kDenseCloudFormatVersion;
  bad["points"] = 7;
  testing::WriteText(dir, "n7.json", bad.dump());
  testing::ExpectErrorAt([&] { ReadDenseCloud(ply, (dir / "n7.json").string()); }, ply, "says 7");
  const fs::path xyz = testing::WriteText(dir, "p.xyz", "1 2 3\n\n# note\n4,5,6\n");
  EXPECT_EQ(ReadPointFile(xyz.string()).size(), 2u);
  testing::ExpectErrorAt([&] { ReadPointFile(testing::WriteText(dir, "q.xyz", "1 2\n").string()); },
                         testing::At(dir / "q.xyz", 1), "expected three numbers");
}

}  // namespace
}  // namespace seamap
