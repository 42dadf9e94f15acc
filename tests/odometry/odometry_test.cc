// `seamap odometry` on the tiny simulated survey: edges against the true
// relative motion, the files it writes, and a blank image giving failed edges
// (covered by the navigation prior), never wrong ones.
#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "support/test_support.h"

namespace seamap {
namespace {

// `check_images` false: the images as they are (ingest would skip a bad pair).
fs::path Ingested(const fs::path& mission, const std::string& name, bool check_images = true) {
  const fs::path out = testing::FreshDir(name) / "out";
  IngestOptions o;
  o.mission = mission.string();
  o.check_images = check_images;
  RunIngest(o, Workspace(out));
  return out;
}

double Angle(const Eigen::Quaterniond& q) { return Eigen::AngleAxisd(q).angle(); }

TEST(Odometry, TinySurveyEdgesMatchTheTrueMotion) {
  const fs::path out = Ingested(testing::TinySurvey(), "Odometry.Tiny");
  const OdometrySummary s = RunOdometry(OdometryOptions{}, Workspace(out));
  EXPECT_EQ(s.num_pairs, 35);
  const auto edges = ReadOdometryEdges(Workspace(out).Odometry().Edges().string());
  ASSERT_EQ(edges.size(), 34u);
  const auto truth = ReadTrajectoryCsv((testing::TinySurvey() / "gt" / "trajectory.csv").string());
  int ok = 0;
  double t2 = 0;
  for (const OdometryEdge& e : edges) {
    if (e.status == EdgeStatus::kFailed) {
      EXPECT_FALSE(e.reason.empty());
      continue;
    }
    const Rigid3 motion = truth[e.from].world_from_camera.Inverse() * truth[e.to].world_from_camera;
    const double dt = (e.to_in_from.translation - motion.translation).norm();
    // Straight legs: millimetres on a 0.5 m step; never a gross error on an edge that is not failed.
    EXPECT_LT(dt, 0.05) << e.from << " -> " << e.to;
    EXPECT_LT(Angle(e.to_in_from.rotation * motion.rotation.inverse()) * 180 / M_PI, 1.0) << e.from;
    EXPECT_GE(e.inliers, 15);
    if (e.status == EdgeStatus::kOk) {
      ++ok;
      t2 += dt * dt;
    }
    EXPECT_TRUE(std::isfinite(e.nav_chi2));
  }
  // Every edge, the turns at the line ends too: the navigation's predicted
  // rotation is taken out of the image before tracking.
  EXPECT_EQ(ok, 34);
  EXPECT_LT(std::sqrt(t2 / ok), 0.01);
  // Tracks: every observation of a track seen at least twice, in the raw images.
  const auto tracks = ReadFeatureTracks(Workspace(out).Odometry().Tracks().string());
  ASSERT_GT(tracks.size(), 500u);
  for (const TrackObservation& o : tracks) {
    EXPECT_GE(o.u_left_px, 0);
    EXPECT_LT(o.u_left_px, 320);
    EXPECT_GT(o.u_left_px, o.u_right_px - 5);  // positive disparity (up to the raw images' distortion)
  }
  // The odometry-only trajectory starts at the first prior pose.
  const auto odo = ReadTrajectoryCsv(Workspace(out).Products().TrajectoryOdometry().string());
  const auto priors = ReadPosePriors(Workspace(out).Ingest().PosePriors().string());
  ASSERT_EQ(odo.size(), 35u);
  EXPECT_LT((odo[0].position_ned_m - priors[0].position_ned_m).norm(), 1e-6);
  EXPECT_TRUE(odo[10].has_geodetic);
  // Its sigmas start at the first prior's and grow along the chain of edges;
  // the position error stays within them.
  EXPECT_NEAR(odo[0].sigma[0], std::sqrt(priors[0].covariance(0, 0)), 1e-6);
  EXPECT_NEAR(odo[0].sigma[5], std::sqrt(priors[0].covariance(5, 5)), 1e-6);
  const double first = odo[0].sigma.head<2>().norm(), last = odo.back().sigma.head<2>().norm();
  EXPECT_GT(last, first);
  EXPECT_GT(odo.back().sigma[5], odo[0].sigma[5]);
  for (size_t i = 0; i < odo.size(); ++i) {
    const Eigen::Vector3d error = odo[i].position_ned_m - truth[i].position_ned_m;
    EXPECT_LT(std::abs(error.x()), 3.5 * odo[i].sigma[0]) << i;
    EXPECT_LT(std::abs(error.y()), 3.5 * odo[i].sigma[1]) << i;
  }
}

TEST(Odometry, WithoutNavigationFailedTrackingIsRescuedByDescriptorMatching) {
  // Vision alone on the tiny survey: nothing predicts the first step or the
  // turns, and without the rescue every edge fails here (the steps are large
  // for 320x240 images). Descriptor matching gives the coarse motion, the
  // tracking starts again from it, and every edge comes out right.
  const fs::path out = Ingested(testing::TinySurvey(), "Odometry.TinyVisionAlone");
  OdometryOptions o;
  o.use_navigation = false;
  const OdometrySummary s = RunOdometry(o, Workspace(out));
  EXPECT_GT(s.rescued, 0);
  EXPECT_EQ(s.num_ok, 34);
  const auto edges = ReadOdometryEdges(Workspace(out).Odometry().Edges().string());
  const auto truth = ReadTrajectoryCsv((testing::TinySurvey() / "gt" / "trajectory.csv").string());
  double t2 = 0, r2 = 0;
  for (const OdometryEdge& e : edges) {
    const Rigid3 motion = truth[e.from].world_from_camera.Inverse() * truth[e.to].world_from_camera;
    const double dt = (e.to_in_from.translation - motion.translation).norm();
    const double dr = Angle(e.to_in_from.rotation * motion.rotation.inverse()) * 180 / M_PI;
    EXPECT_LT(dt, 0.03) << e.from << " -> " << e.to;
    EXPECT_LT(dr, 0.6) << e.from << " -> " << e.to;
    t2 += dt * dt;
    r2 += dr * dr;
  }
  EXPECT_LT(std::sqrt(t2 / edges.size()), 0.01);
  EXPECT_LT(std::sqrt(r2 / edges.size()), 0.25);
  // The rescued pairs' tracks continue: every track observation is in a pair
  // of the survey, in pair order.
  const auto tracks = ReadFeatureTracks(Workspace(out).Odometry().Tracks().string());
  ASSERT_GT(tracks.size(), 500u);
  for (size_t k = 1; k < tracks.size(); ++k) EXPECT_LE(tracks[k - 1].pair, tracks[k].pair);
  // Off, the same survey loses every edge (failed, never wrong).
  o.frontend.rescue_features = "none";
  const OdometrySummary off = RunOdometry(o, Workspace(out));
  EXPECT_EQ(off.rescued, 0);
  EXPECT_LT(off.num_ok, 34);
}

TEST(Odometry, TheCameraRingsVotedMotionMatchesTheTrueMotion) {
  // multicam on the tiny survey with a five-camera ring: monocular motions
  // per ring camera, voted on, scaled by the stereo pair.
  const fs::path out = Ingested(testing::TinyRingSurvey(), "Odometry.Ring");
  OdometryOptions o;
  o.objective = "multicam";
  o.window.size = 2;  // the ring's own estimates
  RunOdometry(o, Workspace(out));
  const auto edges = ReadOdometryEdges(Workspace(out).Odometry().Edges().string());
  const auto truth = ReadTrajectoryCsv((testing::TinyRingSurvey() / "gt" / "trajectory.csv").string());
  int ok = 0;
  double t2 = 0, r2 = 0;
  for (const OdometryEdge& e : edges) {
    if (e.status != EdgeStatus::kOk) {
      EXPECT_FALSE(e.reason.empty());
      continue;
    }
    ++ok;
    EXPECT_EQ(e.method, "klt+multicam");
    const Rigid3 motion = truth[e.from].world_from_camera.Inverse() * truth[e.to].world_from_camera;
    const double dt = (e.to_in_from.translation - motion.translation).norm();
    const double dr = Angle(e.to_in_from.rotation * motion.rotation.inverse()) * 180 / M_PI;
    EXPECT_LT(dt, 0.03) << e.from;
    EXPECT_LT(dr, 0.5) << e.from;
    t2 += dt * dt;
    r2 += dr * dr;
  }
  // Measured: 15 of 34 ok (the turns and their ends fail or disagree with
  // the navigation), 7 mm and 0.09 deg rms.
  EXPECT_GE(ok, 12);
  EXPECT_LT(std::sqrt(t2 / ok), 0.012);
  EXPECT_LT(std::sqrt(r2 / ok), 0.15);
}

TEST(Odometry, MultiCameraWithoutARingIsAClearError) {
  const fs::path out = Ingested(testing::TinySurvey(), "Odometry.NoRing");
  OdometryOptions o;
  o.objective = "multicam";
  testing::ExpectErrorAt([&] { RunOdometry(o, Workspace(out)); }, (out / "work" / "ingest" / "ring.yaml").string(),
                         "needs a camera ring");
  EXPECT_FALSE(fs::exists(Workspace(out).Odometry().Edges()));
}

// Ingest skips a blank frame's pair; odometry given one anyway (ingest's
// checks off) fails its edges rather than corrupting them.
TEST(Odometry, ABlankImageFailsItsEdgesInsteadOfCorruptingThem) {
  const fs::path m = testing::CopyTinyMission("Odometry.Blank");
  const fs::path image = m / "images" / "pair00010_left.png";
  const cv::Mat original = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(original.empty());
  ASSERT_TRUE(cv::imwrite(image.string(), cv::Mat(original.size(), original.type(), cv::Scalar::all(0))));
  const fs::path out = Ingested(m, "Odometry.BlankRun", /*check_images=*/false);
  RunOdometry(OdometryOptions{}, Workspace(out));
  const auto edges = ReadOdometryEdges(Workspace(out).Odometry().Edges().string());
  for (const OdometryEdge& e : edges) {
    if (e.from == 10 || e.to == 10) {
      EXPECT_EQ(e.status, EdgeStatus::kFailed) << e.from << " -> " << e.to;
      EXPECT_FALSE(e.reason.empty());
    }
  }
  // The trajectory crosses the gap on the navigation prior.
  const auto odo = ReadTrajectoryCsv(Workspace(out).Products().TrajectoryOdometry().string());
  const auto priors = ReadPosePriors(Workspace(out).Ingest().PosePriors().string());
  const RigFile rig = ReadRigFile(Workspace(out).Ingest().Rig().string());
  auto camera = [&](int i) { return priors[i].WorldFromVehicle() * rig.vehicle_from_camera; };
  const Rigid3 step_odo = odo[9].world_from_camera.Inverse() * odo[11].world_from_camera;
  const Rigid3 step_prior = camera(9).Inverse() * camera(11);
  EXPECT_LT((step_odo.translation - step_prior.translation).norm(), 1e-5);
  EXPECT_LT(Angle(step_odo.rotation * step_prior.rotation.inverse()), 1e-6);
}

TEST(Odometry, OptionsAreChecked) {
  OdometryOptions o;
  std::string why;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.frontend.features = "surf";
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("features"), std::string::npos);
  o = OdometryOptions{};
  o.objective = "pnp";
  EXPECT_FALSE(o.Check(&why));
  o = OdometryOptions{};
  o.frontend.max_disparity_px = 0.1;
  EXPECT_FALSE(o.Check(&why));
  o = OdometryOptions{};
  o.min_inliers = 2;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(RunOdometry(OdometryOptions{}, Workspace(testing::FreshDir("Odometry.NoIngest"))), Error);
}

}  // namespace
}  // namespace seamap
