// Trajectory metrics on constructed trajectories with known errors.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/formats/trajectory.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rotation.h"
#include "support/test_support.h"

namespace seamap {
namespace {

std::vector<TrajectoryRow> Straight(int n, double step_m) {
  std::vector<TrajectoryRow> rows(n);
  for (int i = 0; i < n; ++i) {
    rows[i].time_s = i;
    rows[i].left = "p" + std::to_string(i) + ".png";
    rows[i].has_camera = rows[i].has_vehicle = true;
    rows[i].position_ned_m = {i * step_m, 0.2 * std::sin(0.3 * i), 30.0};
    rows[i].world_from_camera = Rigid3(RotationFromRollPitchHeading(0, 0, 0.1 * std::sin(0.2 * i)), rows[i].position_ned_m);
  }
  return rows;
}

nlohmann::json Evaluate(const std::string& name, const std::vector<TrajectoryRow>& gt,
                        const std::vector<TrajectoryRow>& est) {
  const fs::path dir = testing::FreshDir(name);
  fs::create_directories(dir / "gt");
  fs::create_directories(dir / "products");
  WriteTrajectoryCsv(gt, (GroundTruthFiles{dir / "gt"}.Trajectory()).string());
  WriteTrajectoryCsv(est, (ProductFiles{dir / "products"}.TrajectoryCsv()).string());
  EvaluateOptions o;
  o.gt = (dir / "gt").string();
  o.products = (dir / "products").string();
  return RunEvaluate(o)["trajectory"];
}

TEST(Evaluate, PerfectEstimateHasZeroError) {
  const auto gt = Straight(60, 0.5);
  const auto m = Evaluate("Evaluate.Perfect", gt, gt);
  EXPECT_EQ(m["pairs"], 60);
  EXPECT_NEAR(m["ate"]["rms_m"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(m["rpe"]["translation_rms_m"].get<double>(), 0.0, 1e-6);
  EXPECT_GT(m["rpe"]["count"].get<int>(), 30);
}

TEST(Evaluate, RigidOffsetIsRemovedByAlignment) {
  const auto gt = Straight(60, 0.5);
  auto est = gt;
  const Rigid3 offset(RotationFromRollPitchHeading(0, 0, 0.05), Eigen::Vector3d(1.0, -2.0, 0.5));
  for (auto& r : est) r.world_from_camera = offset * r.world_from_camera;
  const auto m = Evaluate("Evaluate.Offset", gt, est);
  EXPECT_GT(m["ate"]["rms_m"].get<double>(), 1.0);
  EXPECT_NEAR(m["ate_aligned"]["rms_m"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(m["rpe"]["translation_rms_m"].get<double>(), 0.0, 1e-6);  // relative error ignores a global offset
}

TEST(Evaluate, ScaleDriftShowsAsRelativeError) {
  const auto gt = Straight(81, 0.5);  // 40 m
  auto est = gt;
  for (auto& r : est) r.world_from_camera.translation.x() *= 1.02;  // 2 % too long
  const auto m = Evaluate("Evaluate.Scale", gt, est);
  EXPECT_NEAR(m["rpe"]["translation_pct"].get<double>(), 2.0, 0.1);
  EXPECT_NEAR(m["ate"]["max_m"].get<double>(), 0.8, 1e-6);
}

TEST(Evaluate, SigmaConsistency) {
  const auto gt = Straight(100, 0.5);
  auto est = gt;
  for (size_t i = 0; i < est.size(); ++i) {
    est[i].position_ned_m.x() += (i % 2 ? 1.0 : -1.0);  // 1 m error, stated sigma 1 m
    est[i].sigma.setConstant(1.0);
  }
  const auto m = Evaluate("Evaluate.Sigma", gt, est);
  EXPECT_NEAR(m["horizontal_consistency"]["mean_nees_per_dof"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(m["horizontal_consistency"]["fraction_within_2sigma"].get<double>(), 1.0, 1e-9);
}

TEST(Evaluate, MissingInputsAndBadOptions) {
  EvaluateOptions o;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  o.gt = "/nonexistent/gt";
  o.products = "/nonexistent/products";
  EXPECT_TRUE(o.Check(&why));
  EXPECT_THROW(RunEvaluate(o), Error);
  o.segment_m = 0;
  EXPECT_FALSE(o.Check(&why));
}

TEST(Evaluate, DisparityMapScoresAgainstAMiddleburyStyleTruth) {
  const fs::path dir = testing::FreshDir("Evaluate.Disparity");
  // Truth 20 px everywhere (8-bit, scale 4: value 80); the estimate is 20.5 on
  // the left half, 23 (off by 3) on a quarter, and invalid on the rest.
  cv::Mat truth(40, 40, CV_8U, cv::Scalar(80)), estimate(40, 40, CV_32F, cv::Scalar(std::nan("")));
  estimate(cv::Rect(0, 0, 20, 40)).setTo(20.5);
  estimate(cv::Rect(20, 0, 10, 40)).setTo(23.0);
  ASSERT_TRUE(cv::imwrite((dir / "gt.png").string(), truth));
  ASSERT_TRUE(cv::imwrite((dir / "d.tif").string(), estimate));
  EvaluateOptions o;
  o.disparity = (dir / "d.tif").string();
  o.disparity_gt = (dir / "gt.png").string();
  o.disparity_gt_scale = 4;
  const nlohmann::json j = RunEvaluate(o)["disparity"];
  EXPECT_EQ(j["known"], 1600);
  EXPECT_EQ(j["estimated"], 1200);
  EXPECT_NEAR(j["density"].get<double>(), 0.75, 1e-12);
  EXPECT_NEAR(j["bad1"].get<double>(), 1.0 / 3, 1e-12);
  EXPECT_NEAR(j["bad2"].get<double>(), 1.0 / 3, 1e-12);
  o.disparity_gt.clear();
  std::string why;
  EXPECT_FALSE(o.Check(&why));
}

}  // namespace
}  // namespace seamap
