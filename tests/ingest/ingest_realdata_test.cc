// `seamap ingest` on real public data (label realdata): a KITTI odometry
// sequence (camera-only) and the real ACFR stereo_pose_est.data.
#include <gtest/gtest.h>

#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "support/test_support.h"

namespace seamap {
namespace {

fs::path RequireData(const fs::path& relative) {
  const fs::path p = testing::DataDir() / relative;
  if (!fs::exists(p)) ADD_FAILURE() << "real data missing: " << p << " (set SEAMAP_DATA)";
  return p;
}

TEST(IngestRealData, KittiSequenceIsACameraOnlySurvey) {
  const fs::path seq = RequireData("kitti_odometry/seq06_frames000000-000050");
  const fs::path out = testing::FreshDir("IngestRealData.Kitti") / "out";
  IngestOptions o;
  o.mission = seq.string();
  const IngestSummary s = RunIngest(o, Workspace(out));
  EXPECT_EQ(s.source, MissionSource::kKitti);
  EXPECT_EQ(s.num_pairs, 51);
  const Workspace ws(out);
  const RigFile rig = ReadRigFile(ws.Ingest().Rig().string());
  EXPECT_EQ(rig.stereo.left.width, 1226);
  EXPECT_EQ(rig.stereo.left.height, 370);
  EXPECT_DOUBLE_EQ(rig.stereo.left.fx, 707.0912);
  EXPECT_NEAR(rig.stereo.BaselineM(), 379.8145 / 707.0912, 1e-9);  // P1[0][3] = -fx * b
  EXPECT_LT(rig.stereo.right_from_left.translation.x(), 0.0);     // right camera at +x of the left
  const MissionInfo info = ReadMissionInfo(ws.Ingest().MissionInfo().string());
  EXPECT_FALSE(info.georeferenced);
  const auto priors = ReadPosePriors(ws.Ingest().PosePriors().string());
  ASSERT_EQ(priors.size(), 51u);
  EXPECT_FALSE(priors[10].has_prior);
  EXPECT_NEAR(priors[10].time_s, 1.0, 1e-9);  // times.txt, 10 Hz
  const auto traj = ReadTrajectoryCsv(ws.Products().TrajectoryNavigationCsv().string());
  ASSERT_EQ(traj.size(), 51u);
  EXPECT_TRUE(traj[0].has_camera);
  EXPECT_TRUE(traj[0].world_from_camera.translation.isZero());
  EXPECT_FALSE(traj[1].has_camera);
  EXPECT_FALSE(traj[0].has_geodetic);
  EXPECT_EQ(traj[7].left, "000007.png");
}

TEST(IngestRealData, AcfrStereoPoseFileWithLibsnapperCalibration) {
  const fs::path data = RequireData("acfr_auv_format");
  const fs::path dir = testing::FreshDir("IngestRealData.Acfr");
  const fs::path acfr = dir / "NT15-E03";
  fs::create_directories(acfr);
  fs::create_symlink(data / "stereo_pose_est.data", acfr / "stereo_pose_est.data");
  fs::create_symlink(data / "ng2_20070520_subset1.calib", acfr / "ng2_20070520_subset1.calib");
  IngestOptions o;
  o.mission = acfr.string();
  o.check_images = false;  // the public file ships without its images
  const IngestSummary s = RunIngest(o, Workspace(dir / "out"));
  EXPECT_EQ(s.num_pairs, 4736);
  const Workspace ws(dir / "out");
  const MissionInfo info = ReadMissionInfo(ws.Ingest().MissionInfo().string());
  EXPECT_DOUBLE_EQ(info.origin.latitude_deg, 37.5399999999999991);
  EXPECT_EQ(info.utm.Epsg(), 32653);
  const RigFile rig = ReadRigFile(ws.Ingest().Rig().string());
  EXPECT_EQ(rig.stereo.left.width, 1360);
  EXPECT_NEAR(rig.stereo.left.fx, 1711.824088, 1e-9);
  EXPECT_NEAR(rig.stereo.BaselineM(), 0.06949, 1e-4);
  const auto traj = ReadTrajectoryCsv(ws.Products().TrajectoryNavigationCsv().string());
  ASSERT_EQ(traj.size(), 4736u);
  // First record: camera at X=-180.25 N, Y=416.35 E, Z=966.26 m depth.
  EXPECT_NEAR(traj[0].world_from_camera.translation.x(), -180.2516985319970786, 1e-6);
  EXPECT_NEAR(traj[0].world_from_camera.translation.z(), 966.2567859154922871, 1e-6);
  EXPECT_NEAR(traj[0].time_s, 1442534994.584, 1e-6);
  EXPECT_EQ(traj[0].left, "sx_090900_image0000843_FC.png");
  // The geodetic position recomputed from NED matches the file's own latitude (1e-6 deg ~ 0.1 m).
  EXPECT_NEAR(traj[0].latitude_deg, 37.5383751887904040, 2e-5);
  // With the ACFR downward-camera mount the vehicle is near level throughout.
  int level = 0;
  for (const auto& r : traj) level += std::abs(r.rpy_rad.x()) < 0.35 && std::abs(r.rpy_rad.y()) < 0.35;
  EXPECT_GT(level, 0.99 * traj.size());
}

}  // namespace
}  // namespace seamap
