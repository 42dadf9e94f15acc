// The mission graph and the loop hypotheses on synthetic data with known
// truth: the footprint overlap probability against Monte Carlo sampling of
// the two poses, the relative-pose covariance against Monte Carlo, a
// noise-free graph recovered exactly, and a wrong loop closure that dynamic
// covariance scaling keeps from bending the trajectory.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include "seamap/camera/footprint.h"
#include "seamap/geometry/rotation.h"
#include "seamap/loops/loops.h"
#include "seamap/graph/mission_graph.h"

namespace seamap {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

Rigid3 Perturb(const Rigid3& pose, const Vector6d& d) {
  return Rigid3(Eigen::Quaterniond(RotationFromVector(d.head<3>()) * pose.RotationMatrix()), pose.translation + d.tail<3>());
}

Matrix6d Diagonal(double r_xy, double r_z, double t_xy, double t_z) {
  Matrix6d c = Matrix6d::Zero();
  c.diagonal() << r_xy * r_xy, r_xy * r_xy, r_z * r_z, t_xy * t_xy, t_xy * t_xy, t_z * t_z;
  return c;
}

struct TwoCameras {
  FootprintCamera i, j;
  Matrix6d cross;
};

TwoCameras Cameras(const Eigen::Vector2d& offset, double yaw_deg, double sigma_i, double sigma_j, double correlation) {
  TwoCameras c;
  const Rigid3 mount(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0.0, 0.4));  // camera looks down
  c.i.world_from_vehicle = Rigid3(RotationFromRollPitchHeading(0.02, -0.01, 0.3), Eigen::Vector3d(10, 5, 30));
  c.j.world_from_vehicle =
      Rigid3(RotationFromRollPitchHeading(-0.01, 0.02, 0.3 + yaw_deg * M_PI / 180),
             Eigen::Vector3d(10 + offset.x(), 5 + offset.y(), 30.05));
  c.i.vehicle_from_camera = c.j.vehicle_from_camera = mount;
  c.i.covariance = Diagonal(0.005, 0.03, sigma_i, 0.02);
  c.j.covariance = Diagonal(0.005, 0.03, sigma_j, 0.02);
  c.i.floor_z = c.j.floor_z = 32.4;
  const Vector6d si = c.i.covariance.diagonal().cwiseSqrt(), sj = c.j.covariance.diagonal().cwiseSqrt();
  c.cross = correlation * si.asDiagonal() * sj.asDiagonal().toDenseMatrix();
  return c;
}

const Eigen::Matrix3d kK = (Eigen::Matrix3d() << 300, 0, 159.5, 0, 300, 119.5, 0, 0, 1).finished();

// The fraction of joint samples of both vehicle poses (all six degrees of
// freedom each) whose footprints overlap by min_overlap.
double MonteCarlo(const TwoCameras& c, double min_overlap, int samples) {
  Eigen::Matrix<double, 12, 12> joint;
  joint << c.i.covariance, c.cross, c.cross.transpose(), c.j.covariance;
  const Eigen::Matrix<double, 12, 12> l = joint.llt().matrixL();
  std::mt19937 rng(99);
  std::normal_distribution<double> normal;
  int hits = 0;
  for (int s = 0; s < samples; ++s) {
    Eigen::Matrix<double, 12, 1> z;
    for (int k = 0; k < 12; ++k) z[k] = normal(rng);
    const Eigen::Matrix<double, 12, 1> d = l * z;
    const Rigid3 ci = Perturb(c.i.world_from_vehicle, d.head<6>()) * c.i.vehicle_from_camera;
    const Rigid3 cj = Perturb(c.j.world_from_vehicle, d.tail<6>()) * c.j.vehicle_from_camera;
    const double overlap =
        FootprintOverlap(Footprint(ci, kK, 320, 240, c.i.floor_z), Footprint(cj, kK, 320, 240, c.j.floor_z));
    hits += overlap >= min_overlap;
  }
  return static_cast<double>(hits) / samples;
}

TEST(OverlapProbability, AgreesWithMonteCarloSamplingOfBothPoses) {
  struct Case {
    Eigen::Vector2d offset;
    double yaw_deg, sigma_i, sigma_j, correlation;
  };
  // Footprints are about 2.1 x 1.6 m; offsets near and beyond the 30 %
  // boundary, uncorrelated and strongly correlated poses (a shared drift).
  const Case cases[] = {{{0.9, 0.4}, 10, 0.2, 0.3, 0.0},  {{1.3, 0.2}, 40, 0.25, 0.25, 0.0},
                        {{1.6, 0.6}, 90, 0.4, 0.5, 0.8},  {{0.5, 0.1}, 0, 0.05, 0.05, 0.0},
                        {{6.0, 3.0}, 0, 0.3, 0.3, 0.0},   {{1.4, 0.5}, 170, 0.6, 0.6, 0.9}};
  for (const Case& k : cases) {
    const TwoCameras c = Cameras(k.offset, k.yaw_deg, k.sigma_i, k.sigma_j, k.correlation);
    const double p = OverlapProbability(c.i, c.j, c.cross, kK, 320, 240, 0.3, 4000, 1);
    const double mc = MonteCarlo(c, 0.3, 20000);
    EXPECT_NEAR(p, mc, 0.035) << "offset " << k.offset.transpose() << " yaw " << k.yaw_deg;
  }
  // The cross covariance matters: a shared drift keeps the pair's relative
  // pose certain even when each pose is uncertain.
  const TwoCameras independent = Cameras({0.6, 0.2}, 0, 1.0, 1.0, 0.0);
  const TwoCameras shared = Cameras({0.6, 0.2}, 0, 1.0, 1.0, 0.99);
  const double p_independent = OverlapProbability(independent.i, independent.j, independent.cross, kK, 320, 240, 0.3, 4000, 1);
  const double p_shared = OverlapProbability(shared.i, shared.j, shared.cross, kK, 320, 240, 0.3, 4000, 1);
  EXPECT_LT(p_independent, 0.3);
  EXPECT_GT(p_shared, 0.9);
}

TEST(OverlapProbability, FootprintAndOverlapOfALevelCamera) {
  // A level camera 2 m above the floor sees (w / f) * 2 by (h / f) * 2 metres.
  const Rigid3 camera(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0));
  const std::vector<Eigen::Vector2d> f = Footprint(camera, kK, 320, 240, 2.0);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_NEAR((f[1] - f[0]).norm(), 320.0 / 300 * 2, 1e-9);
  EXPECT_NEAR((f[2] - f[1]).norm(), 240.0 / 300 * 2, 1e-9);
  // Shifted by half the footprint along x (the image columns): half overlap.
  const Rigid3 shifted(Eigen::Quaterniond::Identity(), Eigen::Vector3d(320.0 / 300, 0, 0));
  EXPECT_NEAR(FootprintOverlap(f, Footprint(shifted, kK, 320, 240, 2.0)), 0.5, 1e-4);
  // Looking up: no footprint.
  const Rigid3 up(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())), Eigen::Vector3d::Zero());
  EXPECT_TRUE(Footprint(up, kK, 320, 240, 2.0).empty());
}

TEST(RelativeCameraPose, CovarianceAgreesWithMonteCarlo) {
  const TwoCameras c = Cameras({1.0, 0.5}, 30, 0.2, 0.3, 0.5);
  Rigid3 mean;
  Matrix6d cov;
  RelativeCameraPose(c.i.world_from_vehicle, c.j.world_from_vehicle, c.i.vehicle_from_camera, c.j.vehicle_from_camera,
                     c.i.covariance, c.j.covariance, c.cross, &mean, &cov);
  Eigen::Matrix<double, 12, 12> joint;
  joint << c.i.covariance, c.cross, c.cross.transpose(), c.j.covariance;
  const Eigen::Matrix<double, 12, 12> l = joint.llt().matrixL();
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  Matrix6d sample = Matrix6d::Zero();
  const int n = 20000;
  for (int s = 0; s < n; ++s) {
    Eigen::Matrix<double, 12, 1> z;
    for (int k = 0; k < 12; ++k) z[k] = normal(rng);
    const Eigen::Matrix<double, 12, 1> d = l * z;
    const Rigid3 rel = (Perturb(c.i.world_from_vehicle, d.head<6>()) * c.i.vehicle_from_camera).Inverse() *
                       (Perturb(c.j.world_from_vehicle, d.tail<6>()) * c.j.vehicle_from_camera);
    Vector6d e;
    e.head<3>() = RotationVector(Eigen::Matrix3d(rel.RotationMatrix() * mean.RotationMatrix().transpose()));
    e.tail<3>() = rel.translation - mean.translation;
    sample += e * e.transpose() / n;
  }
  for (int a = 0; a < 6; ++a) {
    EXPECT_NEAR(std::sqrt(sample(a, a)), std::sqrt(cov(a, a)), 0.05 * std::sqrt(cov(a, a)) + 1e-4) << a;
  }
}

// A lawnmower-like track of n vehicle poses with a camera looking down;
// navigation priors, odometry edges and loops from the truth (plus noise).
struct Synthetic {
  std::vector<Rigid3> truth;
  MissionGraphInput input;
};

Synthetic Track(int n, double nav_noise, double odo_noise, unsigned seed) {
  Synthetic s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  const Rigid3 mount(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0.0, 0.4));
  for (int k = 0; k < n; ++k) {
    const int leg = k / (n / 2);
    const double along = (k % (n / 2)) * 0.5;
    const double heading = leg == 0 ? 0.0 : M_PI;
    const Eigen::Vector3d p(leg == 0 ? along : (n / 2 - 1) * 0.5 - along, leg * 1.5, 30.0 + 0.1 * std::sin(0.3 * k));
    s.truth.emplace_back(RotationFromRollPitchHeading(0.02 * std::sin(0.5 * k), 0.01 * std::cos(0.4 * k), heading), p);
    s.input.vehicle_from_camera.push_back(mount);
  }
  // The navigation drifts: a growing offset and heading error.
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
  double heading_drift = 0;
  for (int k = 0; k < n; ++k) {
    if (k > 0) {
      drift += nav_noise * Eigen::Vector3d(normal(rng), normal(rng), 0);
      heading_drift += 0.1 * nav_noise * normal(rng);
    }
    PosePrior p;
    p.index = k;
    p.time_s = k;
    const Eigen::Vector3d rpy = RollPitchHeadingFromRotation(s.truth[k].RotationMatrix());
    p.rpy_rad = rpy + Eigen::Vector3d(0, 0, heading_drift);
    p.position_ned_m = s.truth[k].translation + drift;
    p.altitude_m = 2.0;
    p.covariance = Matrix6d::Identity() * 1e-4;
    p.covariance(0, 0) = p.covariance(1, 1) = 1.0;
    s.input.priors.push_back(p);
  }
  for (int k = 0; k + 1 < n; ++k) {
    OdometryEdge e;
    e.from = k;
    e.to = k + 1;
    const Rigid3 truth = (s.truth[k] * mount).Inverse() * (s.truth[k + 1] * mount);
    Vector6d d;
    d << 0.1 * odo_noise * normal(rng), 0.1 * odo_noise * normal(rng), 0.1 * odo_noise * normal(rng),
        odo_noise * normal(rng), odo_noise * normal(rng), odo_noise * normal(rng);
    e.to_in_from = Perturb(truth, d);
    e.covariance = Diagonal(std::max(0.1 * odo_noise, 1e-6), std::max(0.1 * odo_noise, 1e-6), std::max(odo_noise, 1e-6),
                            std::max(odo_noise, 1e-6));
    s.input.odometry.push_back(e);
  }
  return s;
}

LoopClosure Loop(const Synthetic& s, int i, int j, const Rigid3& error) {
  LoopClosure l;
  l.from = i;
  l.to = j;
  l.accepted = true;
  const Rigid3& m = s.input.vehicle_from_camera[i];
  l.to_in_from = (s.truth[i] * m).Inverse() * (s.truth[j] * m) * error;
  l.covariance = Diagonal(1e-3, 1e-3, 2e-3, 2e-3);
  return l;
}

double AlignedError(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate) {
  // Relative to the first pose: the shape, not the georeference.
  double sum = 0;
  for (size_t k = 0; k < truth.size(); ++k) {
    const Rigid3 a = truth.front().Inverse() * truth[k], b = estimate.front().Inverse() * estimate[k];
    sum += (a.translation - b.translation).squaredNorm();
  }
  return std::sqrt(sum / truth.size());
}

TEST(MissionGraph, NoiseFreeMeasurementsGiveTheTruth) {
  Synthetic s = Track(40, 0.0, 0.0, 1);
  s.input.loops.push_back(Loop(s, 2, 37, Rigid3()));
  const MissionGraphResult r = OptimizeMissionGraph(OptimizeOptions{}, s.input, {}, nullptr, "synthetic");
  for (size_t k = 0; k < s.truth.size(); ++k) {
    EXPECT_LT((r.world_from_vehicle[k].translation - s.truth[k].translation).norm(), 1e-6) << k;
    EXPECT_LT(RotationAngleBetween(r.world_from_vehicle[k].rotation, s.truth[k].rotation), 1e-7) << k;
  }
  ASSERT_EQ(r.covariance.size(), s.truth.size());
  EXPECT_GT(r.covariance[20](3, 3), 0);
}

TEST(MissionGraph, LoopClosuresRemoveTheDriftAndAWrongOneIsScaledDown) {
  Synthetic s = Track(60, 0.05, 0.002, 3);
  const double dr = AlignedError(s.truth, [&] {
    std::vector<Rigid3> p;
    for (const PosePrior& q : s.input.priors) p.push_back(q.WorldFromVehicle());
    return p;
  }());
  // True loops between the two legs (which run side by side, 1.5 m apart).
  for (int k = 2; k < 28; k += 3) s.input.loops.push_back(Loop(s, k, 59 - k, Rigid3()));
  const MissionGraphResult clean = OptimizeMissionGraph(OptimizeOptions{}, s.input, {}, nullptr, "synthetic");
  const double clean_error = AlignedError(s.truth, clean.world_from_vehicle);
  EXPECT_LT(clean_error, 0.2 * dr) << "dead reckoning " << dr;
  // A false loop: 1 m and 20 degrees off.
  s.input.loops.push_back(
      Loop(s, 5, 40, Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(1, 0, 0))));
  const MissionGraphResult robust = OptimizeMissionGraph(OptimizeOptions{}, s.input, {}, nullptr, "synthetic");
  EXPECT_LT(AlignedError(s.truth, robust.world_from_vehicle), clean_error + 0.01);
  ASSERT_EQ(robust.loop_weight.size(), s.input.loops.size());
  EXPECT_LT(robust.loop_weight.back(), 0.01);
  for (size_t l = 0; l + 1 < robust.loop_weight.size(); ++l) EXPECT_GT(robust.loop_weight[l], 0.9) << l;
}

TEST(MissionGraph, CrossCovariancesOfTheRequestedPairs) {
  Synthetic s = Track(30, 0.05, 0.002, 4);
  const MissionGraphResult r = OptimizeMissionGraph(
      OptimizeOptions{}, s.input, {},
      [](const MissionGraphResult& g) {
        EXPECT_EQ(g.covariance.size(), 30u);  // the marginals come first
        return std::vector<std::pair<int, int>>{{3, 4}, {20, 3}, {5, 5}};
      },
      "synthetic");
  ASSERT_EQ(r.cross_pairs.size(), 2u);  // sorted, the diagonal one dropped
  EXPECT_EQ(r.cross_pairs[0], std::make_pair(3, 4));
  EXPECT_EQ(r.cross_pairs[1], std::make_pair(3, 20));
  // Neighbours along a drifting track are strongly correlated.
  const double rho = r.cross_covariance[0](3, 3) / std::sqrt(r.covariance[3](3, 3) * r.covariance[4](3, 3));
  EXPECT_GT(rho, 0.9);
}

}  // namespace
}  // namespace seamap
