#include <gtest/gtest.h>

#include <random>

#include <ceres/gradient_checker.h>

#include "seamap/camera/reprojection_cost.h"
#include "seamap/camera/triangulation.h"

namespace seamap {
namespace {

PinholeCamera Rectified() {
  return {640, 480, 600, 600, 320, 240, {}};  // width, height, fx, fy, cx, cy, no distortion
}

// Sample covariance of a point triangulated from noisy pixels.
template <typename F>
Eigen::Matrix3d MonteCarlo(F triangulate, int n, Eigen::Vector3d* mean) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) pts.push_back(triangulate(i));
  *mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) *mean += p / n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - *mean) * (p - *mean).transpose() / (n - 1);
  return cov;
}

TEST(Triangulation, RectifiedExactAndCovarianceMatchesMonteCarlo) {
  const PinholeCamera c = Rectified();
  const double b = 0.1;
  const Eigen::Vector3d truth(0.3, -0.2, 2.0);
  const Eigen::Vector2d left(c.fx * truth.x() / truth.z() + c.cx, c.fy * truth.y() / truth.z() + c.cy);
  const double right_u = left.x() - c.fx * b / truth.z();
  const TriangulatedPoint t = TriangulateRectified(c, b, left, right_u, 0.3);
  ASSERT_TRUE(t.valid);
  EXPECT_TRUE(t.point.isApprox(truth, 1e-12));
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.3);
  Eigen::Vector3d mean;
  const Eigen::Matrix3d mc = MonteCarlo(
      [&](int) {
        return TriangulateRectified(c, b, left + Eigen::Vector2d(noise(rng), noise(rng)), right_u + noise(rng), 0.3).point;
      },
      20000, &mean);
  // First order is accurate to a few per cent at 30 px disparity.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(std::sqrt(mc(i, i)) / std::sqrt(t.covariance(i, i)), 1.0, 0.05) << i;
  EXPECT_NEAR(mc(0, 2) / std::sqrt(mc(0, 0) * mc(2, 2)),
              t.covariance(0, 2) / std::sqrt(t.covariance(0, 0) * t.covariance(2, 2)), 0.05);
  EXPECT_FALSE(TriangulateRectified(c, b, left, left.x() + 1.0, 0.3).valid);  // negative disparity
}

TEST(Triangulation, TwoViewWithDistortionMatchesMonteCarlo) {
  PinholeCamera left = Rectified(), right = Rectified();
  left.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  right.distortion = {-0.04, 0.01, 0.0005, 0.0, 0.0};
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Rigid3 right_from_left(r, -(r * Eigen::Vector3d(0.12, 0, 0)));
  const Eigen::Vector3d truth(-0.25, 0.15, 1.8);
  const Eigen::Vector2d pl = left.Project(truth), pr = right.Project(right_from_left * truth);
  const TriangulatedPoint t = TriangulateTwoView(left, right, right_from_left, pl, pr, 0.25);
  ASSERT_TRUE(t.valid);
  EXPECT_LT((t.point - truth).norm(), 1e-8);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.25);
  Eigen::Vector3d mean;
  const Eigen::Matrix3d mc = MonteCarlo(
      [&](int) {
        return TriangulateTwoView(left, right, right_from_left, pl + Eigen::Vector2d(noise(rng), noise(rng)),
                                  pr + Eigen::Vector2d(noise(rng), noise(rng)), 0.25)
            .point;
      },
      5000, &mean);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(std::sqrt(mc(i, i)) / std::sqrt(t.covariance(i, i)), 1.0, 0.06) << i;
}

TEST(Triangulation, ReprojectionCostJacobianMatchesNumericDifferentiation) {
  PinholeCamera c = Rectified();
  c.distortion = {-0.08, 0.02, 0.001, -0.0005, 0.003};
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::unique_ptr<ceres::CostFunction> cost(
      ReprojectionCost::Create(c, Rigid3(r, Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector2d(300, 200)));
  ceres::NumericDiffOptions numeric;
  const std::vector<const ceres::Manifold*>* manifolds = nullptr;
  ceres::GradientChecker checker(cost.get(), manifolds, numeric);
  const Eigen::Vector3d point(0.4, -0.3, 2.2);
  const double* parameters[1] = {point.data()};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
}

}  // namespace
}  // namespace seamap
