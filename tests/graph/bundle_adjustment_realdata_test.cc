// Bundle adjustment on a real BAL problem (label realdata): the Ladybug
// problem cut to 1800 points. Every linear solver reaches the same minimum,
// and the cost falls by the factor the full problem shows (about 64x there).
#include <gtest/gtest.h>

#include "seamap/graph/bundle_adjustment.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(BalRealData, LadybugSubsetEverySolverReachesTheSameMinimum) {
  const fs::path path = testing::DataDir() / "bal" / "bal-ladybug-problem-49-7776-pre-shrink-1800.txt";
  if (!fs::exists(path)) {
    ADD_FAILURE() << "real data missing: " << path << " (set SEAMAP_DATA)";
    return;
  }
  const BalProblem problem = ReadBal(path.string());
  EXPECT_EQ(problem.cameras.size(), 49u);
  EXPECT_EQ(problem.points.size(), 1800u);
  EXPECT_EQ(problem.observations.size(), 10863u);
  double reference = 0;
  for (const char* solver : {"sparse_schur", "dense_schur", "iterative_schur"}) {
    BalProblem p = problem;
    BundleAdjustmentOptions o;
    o.solver = solver;
    o.function_tolerance = 1e-10;
    const BundleAdjustmentSummary s = AdjustBundle(o, &p);
    EXPECT_LT(s.final_cost, s.initial_cost / 20) << solver;
    if (reference == 0) reference = s.final_cost;
    EXPECT_NEAR(s.final_cost, reference, 1e-4 * reference) << solver;
  }
}

}  // namespace
}  // namespace seamap
