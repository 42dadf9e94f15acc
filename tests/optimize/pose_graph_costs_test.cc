// The pose-graph cost functors' Jacobians (autodiff) against central numeric
// differentiation, at random poses and measurements.
#include <random>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "pose_graph_costs.h"

namespace seamap::pose_graph {
namespace {

// Autodiff against numeric Jacobians of a functor with the given block sizes.
template <typename Functor, int R, int... Sizes>
void ExpectJacobiansAgree(const Functor& functor, std::vector<std::vector<double>> parameters, const char* name) {
  ceres::AutoDiffCostFunction<Functor, R, Sizes...> autodiff(new Functor(functor));
  ceres::NumericDiffCostFunction<Functor, ceres::CENTRAL, R, Sizes...> numeric(new Functor(functor));
  std::vector<const double*> blocks;
  for (auto& p : parameters) blocks.push_back(p.data());
  double ra[R], rn[R];
  std::vector<std::vector<double>> ja, jn;
  std::vector<double*> pa, pn;
  for (auto& p : parameters) {
    ja.emplace_back(R * p.size());
    jn.emplace_back(R * p.size());
  }
  for (size_t k = 0; k < parameters.size(); ++k) {
    pa.push_back(ja[k].data());
    pn.push_back(jn[k].data());
  }
  ASSERT_TRUE(autodiff.Evaluate(blocks.data(), ra, pa.data()));
  ASSERT_TRUE(numeric.Evaluate(blocks.data(), rn, pn.data()));
  for (int r = 0; r < R; ++r) EXPECT_NEAR(ra[r], rn[r], 1e-12) << name;
  for (size_t k = 0; k < parameters.size(); ++k) {
    for (size_t e = 0; e < ja[k].size(); ++e) {
      EXPECT_NEAR(ja[k][e], jn[k][e], 1e-6 * (1 + std::abs(jn[k][e]))) << name << " block " << k << " entry " << e;
    }
  }
}

std::vector<double> RandomQuaternion(std::mt19937* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(*rng), g(*rng), g(*rng), g(*rng));
  q.normalize();
  return {q.x(), q.y(), q.z(), q.w()};
}

TEST(PoseGraphCosts, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  auto vec = [&](int n) {
    std::vector<double> v(static_cast<size_t>(n));
    for (double& x : v) x = g(rng);
    return v;
  };
  for (int trial = 0; trial < 5; ++trial) {
    const std::vector<double> qm = RandomQuaternion(&rng);
    const Eigen::Quaterniond m(qm[3], qm[0], qm[1], qm[2]);
    const Eigen::Vector3d t(g(rng), g(rng), g(rng));
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Random();
    const Eigen::Matrix<double, 6, 6> u = (a.transpose() * a + Eigen::Matrix<double, 6, 6>::Identity()).llt().matrixU();
    ExpectJacobiansAgree<SeSync3Cost, 12, 4, 3, 4, 3>(SeSync3Cost{m.toRotationMatrix(), t, 1.7, 0.6},
                                                      {RandomQuaternion(&rng), vec(3), RandomQuaternion(&rng), vec(3)},
                                                      "sesync 3-D");
    ExpectJacobiansAgree<Full3Cost, 6, 4, 3, 4, 3>(Full3Cost{m, t, u},
                                                   {RandomQuaternion(&rng), vec(3), RandomQuaternion(&rng), vec(3)},
                                                   "full 3-D");
    const Eigen::Matrix3d u2 = u.topLeftCorner<3, 3>();
    ExpectJacobiansAgree<SeSync2Cost, 6, 1, 2, 1, 2>(SeSync2Cost{0.4, Eigen::Vector2d(1, -2), 1.3, 0.8},
                                                     {vec(1), vec(2), vec(1), vec(2)}, "sesync 2-D");
    ExpectJacobiansAgree<Full2Cost, 3, 1, 2, 1, 2>(Full2Cost{0.4, Eigen::Vector2d(1, -2), u2},
                                                   {vec(1), vec(2), vec(1), vec(2)}, "full 2-D");
    ExpectJacobiansAgree<ChordalRowCost<3>, 3, 3, 3>(ChordalRowCost<3>{m.toRotationMatrix(), 1.2}, {vec(3), vec(3)},
                                                     "chordal row");
  }
}

}  // namespace
}  // namespace seamap::pose_graph
