// The sliding-window bundle adjustment on a synthetic forward motion with a
// known disparity offset and gross outliers: the poses improve on their
// (perturbed) guesses and the offset is recovered.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "window.h"

namespace seamap::odometry {
namespace {

const RectifiedCamera kCamera{700.0, 700.0, 620.0, 188.0, 0.54};

Eigen::Vector3d Observe(const Eigen::Vector3d& x, double offset_px) {
  return {kCamera.fx * x.x() / x.z() + kCamera.cx, kCamera.fy * x.y() / x.z() + kCamera.cy,
          kCamera.fx * (x.x() - kCamera.baseline_m) / x.z() + kCamera.cx + offset_px};
}

Rigid3 Perturb(const Rigid3& t, double sigma_m, double sigma_rad, std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d r(n(*rng) * sigma_rad, n(*rng) * sigma_rad, n(*rng) * sigma_rad);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(r.norm(), r.norm() > 0 ? r.normalized() : Eigen::Vector3d::UnitX()));
  return Rigid3(q * t.rotation, t.translation + sigma_m * Eigen::Vector3d(n(*rng), n(*rng), n(*rng)));
}

struct Errors {
  double translation_m = 0, rotation_rad = 0;  // worst relative motion between consecutive pairs
};

Errors RelativeErrors(const std::vector<Rigid3>& estimate, const std::vector<Rigid3>& truth) {
  Errors e;
  for (size_t k = 1; k < truth.size(); ++k) {
    const Rigid3 a = estimate[k - 1].Inverse() * estimate[k], b = truth[k - 1].Inverse() * truth[k];
    e.translation_m = std::max(e.translation_m, (a.translation - b.translation).norm());
    e.rotation_rad = std::max(e.rotation_rad, RotationAngleBetween(a.rotation, b.rotation));
  }
  return e;
}

TEST(SlidingWindow, RefinesPosesAndRecoversTheDisparityOffset) {
  constexpr int kFrames = 6;
  constexpr double kOffsetPx = 0.8, kSigmaPx = 0.5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(4.0, 40.0), pick(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, kSigmaPx);
  // Forward along z at 1 m per pair, with a slow turn.
  std::vector<Rigid3> truth;
  for (int k = 0; k < kFrames; ++k) {
    truth.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitY())),
                       Eigen::Vector3d(0.02 * k, 0.0, 1.0 * k));
  }
  std::vector<std::vector<WindowObservation>> seen(kFrames);
  int outliers = 0;
  for (int64_t id = 0; id < 600; ++id) {
    const double z = depth(rng);
    const Eigen::Vector3d world(u(rng) * 0.8 * z, u(rng) * 0.25 * z, z);
    for (int k = 0; k < kFrames; ++k) {
      const Eigen::Vector3d x = truth[k].Inverse() * world;
      if (x.z() < 2.0) continue;
      Eigen::Vector3d px = Observe(x, kOffsetPx) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      if (px.x() < 0 || px.x() > 1240 || px.y() < 0 || px.y() > 375) continue;
      if (pick(rng) < 0.05) {
        px += Eigen::Vector3d(8 * u(rng), 8 * u(rng), 8 * u(rng));
        ++outliers;
      }
      seen[static_cast<size_t>(k)].push_back({id, k, px});
    }
  }
  ASSERT_GT(outliers, 50);

  WindowOptions o = OdometryOptions().window;  // the stage's defaults
  o.size = kFrames;
  o.max_points = 300;
  o.offset_sigma_px = 1.0;
  SlidingWindow window(kCamera, o);
  std::vector<Rigid3> guess;
  for (int k = 0; k < kFrames; ++k) {
    guess.push_back(k == 0 ? truth[0] : Perturb(truth[static_cast<size_t>(k)], 0.03, 0.004, &rng));
    window.Add(k, guess.back(), seen[static_cast<size_t>(k)]);
  }
  const Errors before = RelativeErrors(guess, truth);
  double offset = 0.0, variance = 0.0;
  ASSERT_TRUE(window.Optimize(&offset, &variance));
  ASSERT_TRUE(window.Optimize(&offset, &variance));  // the outliers are out after the first
  std::vector<Rigid3> refined;
  for (int k = 0; k < kFrames; ++k) refined.push_back(window.Pose(k));
  const Errors after = RelativeErrors(refined, truth);
  EXPECT_LT(after.translation_m, 0.01) << "before " << before.translation_m;
  EXPECT_LT(after.rotation_rad, 3e-4) << "before " << before.rotation_rad;
  EXPECT_LT(after.translation_m, 0.3 * before.translation_m);
  // The offset within 4 sigma of the truth, and the sigma small enough to matter.
  ASSERT_GT(variance, 0.0);
  EXPECT_LT(std::abs(offset - kOffsetPx), 4 * std::sqrt(variance)) << offset << " ± " << std::sqrt(variance);
  EXPECT_LT(std::sqrt(variance), 0.1);
}

TEST(SlidingWindow, TheOldestPairLeavesAndAResetForgetsEverything) {
  WindowOptions o = OdometryOptions().window;  // the stage's defaults
  o.size = 3;
  SlidingWindow window(kCamera, o);
  for (int k = 0; k < 5; ++k) window.Add(k, Rigid3::Identity(), {});
  EXPECT_EQ(window.Frames(), (std::vector<int>{2, 3, 4}));
  double offset = 0;
  EXPECT_FALSE(window.Optimize(&offset));  // no points: nothing to refine
  window.Reset();
  EXPECT_TRUE(window.Frames().empty());
}

}  // namespace
}  // namespace seamap::odometry
