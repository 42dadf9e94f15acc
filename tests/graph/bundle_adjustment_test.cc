// Bundle adjustment of BAL problems: the reader's errors, a synthetic problem
// with exact observations recovered from perturbed cameras and points, and
// (label realdata, in bundle_adjustment_realdata_test.cc) a real Ladybug problem.
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "seamap/core/error.h"
#include "seamap/graph/bundle_adjustment.h"
#include "support/test_support.h"

namespace seamap {
namespace {

// BAL's projection (as the optimiser models it), for making observations.
Eigen::Vector2d Project(const Eigen::Matrix<double, 9, 1>& c, const Eigen::Vector3d& x) {
  const Eigen::Vector3d w = c.head<3>();
  const Eigen::Matrix3d r = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                         : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d p = r * x + c.segment<3>(3);
  const Eigen::Vector2d q(-p.x() / p.z(), -p.y() / p.z());
  return c[6] * (1 + q.squaredNorm() * (c[7] + c[8] * q.squaredNorm())) * q;
}

TEST(Bal, SyntheticProblemConvergesToZeroCost) {
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  BalProblem p;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 9, 1> c;
    c << 0.05 * g(rng), 0.05 * g(rng), 0.05 * g(rng), 0.5 * k - 1.25, 0.1 * g(rng), -10.0, 500, -1e-7, 1e-13;
    p.cameras.push_back(c);
  }
  for (int i = 0; i < 200; ++i) p.points.emplace_back(4 * g(rng), 3 * g(rng), g(rng));
  for (int i = 0; i < 200; ++i) {
    for (int k = 0; k < 6; ++k) p.observations.push_back({k, i, Project(p.cameras[k], p.points[i])});
  }
  BalProblem start = p;
  for (auto& x : start.points) x += 0.02 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  for (size_t k = 1; k < start.cameras.size(); ++k) start.cameras[k].segment<3>(3) += 0.01 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  for (const char* solver : {"dense_schur", "sparse_schur", "iterative_schur"}) {
    BalProblem q = start;
    BundleAdjustmentOptions o;
    o.solver = solver;
    o.function_tolerance = 1e-12;
    const BundleAdjustmentSummary s = AdjustBundle(o, &q);
    EXPECT_GT(s.initial_cost, 1.0) << solver;
    EXPECT_LT(s.final_cost, 1e-8) << solver;
  }
}

TEST(Bal, MalformedFilesNameTheLine) {
  const fs::path dir = testing::FreshDir("Bal.Errors");
  const fs::path range = testing::WriteText(dir, "range.txt", "1 1 1\n0 3 1.0 2.0\n");
  testing::ExpectErrorAt([&] { ReadBal(range.string()); }, testing::At(range, 2), "out of range");
  const fs::path cut = testing::WriteText(dir, "cut.txt", "1 1 1\n0 0 1.0 2.0\n1\n2\n");
  testing::ExpectErrorAt([&] { ReadBal(cut.string()); }, testing::At(cut, 5), "unexpected end of file");
  const fs::path header = testing::WriteText(dir, "header.txt", "cameras\n");
  testing::ExpectErrorAt([&] { ReadBal(header.string()); }, testing::At(header, 1), "expected the header");
  // Blank lines are whitespace (dubrovnik-3-7-pre.txt has one after its header); lines keep their numbers.
  std::string text = "1 1 1\n\n0 0 1.5 -2.5\n";
  for (int k = 0; k < 12; ++k) text += std::to_string(k + 1) + "\n";
  const BalProblem p = ReadBal(testing::WriteText(dir, "blank.txt", text).string());
  ASSERT_EQ(p.observations.size(), 1u);
  EXPECT_EQ(p.observations[0].pixel.y(), -2.5);
  EXPECT_EQ(p.cameras[0][8], 9.0);
  EXPECT_EQ(p.points[0][2], 12.0);
  const fs::path late = testing::WriteText(dir, "late.txt", "1 1 1\n\n0 x 1.0 2.0\n");
  testing::ExpectErrorAt([&] { ReadBal(late.string()); }, testing::At(late, 3), "expected an observation");
}

}  // namespace
}  // namespace seamap
