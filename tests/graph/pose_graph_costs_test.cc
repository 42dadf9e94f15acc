// The pose-graph and mission-graph cost functors' Jacobians (autodiff)
// against central numeric differentiation, at random poses and measurements.
#include <random>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "graph/mission_costs.h"
#include "graph/pose_graph_costs.h"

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

TEST(MissionCosts, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  auto pose = [&](double scale) {
    std::vector<double> p = RandomQuaternion(&rng);
    for (int k = 0; k < 3; ++k) p.push_back(scale * g(rng));
    return p;
  };
  auto rigid = [&](double scale) {
    const std::vector<double> p = pose(scale);
    return Rigid3(Eigen::Quaterniond(p[3], p[0], p[1], p[2]), Eigen::Vector3d(p[4], p[5], p[6]));
  };
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Random();
    const Eigen::Matrix<double, 6, 6> w = (a.transpose() * a + Eigen::Matrix<double, 6, 6>::Identity()).llt().matrixU();
    const Rigid3 mi = rigid(0.5), mj = rigid(0.5), measured = rigid(1.0);
    ExpectJacobiansAgree<mission::RelativeCost, 6, 7, 7>(
        mission::RelativeCost{mi.rotation, mj.rotation, measured.rotation, mi.translation, mj.translation,
                              measured.translation, w},
        {pose(3.0), pose(3.0)}, "relative camera pose");
    // A vehicle near level (roll and pitch away from the poles of the Euler angles).
    const Eigen::Quaterniond level(Eigen::AngleAxisd(g(rng), Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(0.1 * g(rng), Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(0.1 * g(rng), Eigen::Vector3d::UnitX()));
    ExpectJacobiansAgree<mission::AttitudeDepthCost, 4, 7, 1>(
        mission::AttitudeDepthCost{30.0, 0.02, -0.03, 3.1, 0.01, 0.002, 0.002, 0.02},
        {{level.x(), level.y(), level.z(), level.w(), g(rng), g(rng), 30 + g(rng)}, {0.01 * g(rng)}},
        "attitude and depth");
    ExpectJacobiansAgree<mission::HorizontalCost, 2, 7>(
        mission::HorizontalCost{Eigen::Vector2d(g(rng), g(rng)), Eigen::Vector2d(g(rng), g(rng)),
                                Eigen::Matrix2d(w.topLeftCorner<2, 2>())},
        {pose(3.0)}, "horizontal position");
    // A point 2 m in front of a downward camera on a vehicle at the origin.
    const PinholeCamera cam{640, 480, 600, 601, 320, 240, {-0.1, 0.02, 0.001, -0.0005, 0.003}};
    const Rigid3 right_from_left(Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY())),
                                 Eigen::Vector3d(-0.1, 0.001, 0.002));
    const Rigid3 mount(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0, 0.4));
    const Eigen::Vector3d x(0.2 * g(rng), 0.2 * g(rng), 2.4 + 0.1 * g(rng));
    const std::vector<double> vehicle = {0, 0, 0.01 * g(rng), 1, 0.01 * g(rng), 0.01 * g(rng), 0.01 * g(rng)};
    ExpectJacobiansAgree<mission::StereoTrackCost, 4, 7, 3>(
        mission::StereoTrackCost{cam, cam, right_from_left.rotation, mount.rotation, right_from_left.translation,
                                 mount.translation, Eigen::Vector4d(300, 250, 280, 251), 1.0},
        {vehicle, {x.x(), x.y(), x.z()}}, "stereo track observation");
    // The same with the rig refined: its rotation (x y z w) and translation as parameters.
    const Eigen::Quaterniond& q = right_from_left.rotation;
    ExpectJacobiansAgree<mission::StereoTrackCost, 4, 7, 3, 4, 3>(
        mission::StereoTrackCost{cam, cam, right_from_left.rotation, mount.rotation, right_from_left.translation,
                                 mount.translation, Eigen::Vector4d(300, 250, 280, 251), 1.0},
        {vehicle,
         {x.x(), x.y(), x.z()},
         {q.x(), q.y(), q.z(), q.w()},
         {right_from_left.translation.x(), right_from_left.translation.y(), right_from_left.translation.z()}},
        "stereo track observation, rig refined");
  }
}

}  // namespace
}  // namespace seamap::pose_graph
