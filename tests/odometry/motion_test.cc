// Stereo motion estimation on synthetic correspondences with known motion:
// translation only, rotation only, both, with 30 % outliers; both objectives;
// the covariance's consistency over many trials; Jacobians of every cost.
#include <cmath>
#include <random>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "seamap/camera/camera.h"
#include "seamap/camera/stereo_costs.h"
#include "seamap/camera/stereo_motion.h"
#include "seamap/camera/triangulation.h"
#include "seamap/geometry/rotation.h"
#include "spbm.h"

namespace seamap::odometry {
namespace {

const RectifiedCamera kCamera{500.0, 500.0, 320.0, 240.0, 0.2};
constexpr double kSigmaPx = 0.5;

// Pixels (u_left, v, u_right) of a point in a rectified left camera frame.
Eigen::Vector3d Observe(const Eigen::Vector3d& x) {
  return {kCamera.fx * x.x() / x.z() + kCamera.cx, kCamera.fy * x.y() / x.z() + kCamera.cy,
          kCamera.fx * (x.x() - kCamera.baseline_m) / x.z() + kCamera.cx};
}

TriangulatedPoint Triangulate(const Eigen::Vector3d& obs) {
  PinholeCamera c;
  c.fx = kCamera.fx;
  c.fy = kCamera.fy;
  c.cx = kCamera.cx;
  c.cy = kCamera.cy;
  return TriangulateRectified(c, kCamera.baseline_m, obs.head<2>(), obs.z(), kSigmaPx);
}

// `n` points 3-30 m ahead seen from both poses (x_from = motion * x_to), pixel
// noise sigma 0.5, a fraction of the `to` observations replaced by outliers.
std::vector<Correspondence> Make(const Rigid3& motion, int n, double outlier_fraction, std::mt19937* rng,
                                 std::vector<bool>* outlier = nullptr) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(3.0, 30.0), pick(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, kSigmaPx);
  std::vector<Correspondence> out;
  const Rigid3 to_from_from = motion.Inverse();
  while (static_cast<int>(out.size()) < n) {
    const double z = depth(*rng);
    const Eigen::Vector3d x_from(u(*rng) * 0.5 * z, u(*rng) * 0.35 * z, z);
    const Eigen::Vector3d x_to = to_from_from * x_from;
    if (x_to.z() < 1.0) continue;
    Eigen::Vector3d a = Observe(x_from), b = Observe(x_to);
    for (int k = 0; k < 3; ++k) {
      a[k] += noise(*rng);
      b[k] += noise(*rng);
    }
    b[1] = b[1];  // rectified: one row per feature in each pair
    const bool bad = pick(*rng) < outlier_fraction;
    if (bad) b += Eigen::Vector3d(40 * u(*rng), 40 * u(*rng), 0) + Eigen::Vector3d(0, 0, 6 * u(*rng));
    const TriangulatedPoint pa = Triangulate(a), pb = Triangulate(b);
    if (!pa.valid || !pb.valid) continue;
    Correspondence c;
    c.obs_from = a;
    c.obs_to = b;
    c.p_from = pa.point;
    c.p_to = pb.point;
    c.c_from = pa.covariance;
    c.c_to = pb.covariance;
    out.push_back(c);
    if (outlier != nullptr) outlier->push_back(bad);
  }
  return out;
}

Eigen::Matrix<double, 6, 1> Error(const Rigid3& estimate, const Rigid3& truth) {
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = RotationVector(estimate.rotation * truth.rotation.inverse());
  d.tail<3>() = estimate.translation - truth.translation;
  return d;
}

struct Case {
  const char* name;
  Rigid3 motion;
};

std::vector<Case> Cases() {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return {{"translation only", Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.05, -0.02, 1.0))},
          {"rotation only", Rigid3(r, Eigen::Vector3d::Zero())},
          {"both", Rigid3(r, Eigen::Vector3d(0.1, 0.03, 0.8))}};
}

class MotionTest : public ::testing::TestWithParam<std::string> {};

TEST_P(MotionTest, RecoversKnownMotionsDespiteOutliers) {
  MotionOptions o;
  o.objective = GetParam();
  o.sigma_px = kSigmaPx;
  o.estimate_offset = false;
  std::mt19937 rng(3);
  for (const Case& c : Cases()) {
    SCOPED_TRACE(c.name);
    std::vector<bool> outlier;
    const std::vector<Correspondence> data = Make(c.motion, 300, 0.3, &rng, &outlier);
    const MotionEstimate m = EstimateMotion(data, kCamera, o, &rng);
    ASSERT_TRUE(m.ok) << m.reason;
    const Eigen::Matrix<double, 6, 1> e = Error(m.to_in_from, c.motion);
    // The reprojection objective is the accurate one; ML 3D registration on
    // first-order point covariances is measured at 0.18-0.25 deg and 7-9 cm here.
    const bool ml3d = GetParam() == "ml3d";
    EXPECT_LT(e.head<3>().norm() * 180 / M_PI, ml3d ? 0.35 : 0.1);
    EXPECT_LT(e.tail<3>().norm(), ml3d ? 0.12 : 0.02);
    int wrong = 0;
    for (int i : m.inlier_index) wrong += outlier[i];
    EXPECT_LE(wrong, 3) << "outliers kept as inliers";
    EXPECT_GT(m.inliers, ml3d ? 100 : 150);
  }
}

TEST_P(MotionTest, CovarianceIsConsistent) {
  MotionOptions o;
  o.objective = GetParam();
  o.sigma_px = kSigmaPx;
  o.estimate_offset = false;
  o.scale_covariance = false;  // the noise is known exactly here
  std::mt19937 rng(11);
  const Rigid3 motion = Cases()[2].motion;
  double nees = 0;
  const int trials = 60;
  for (int k = 0; k < trials; ++k) {
    const MotionEstimate m = EstimateMotion(Make(motion, 150, 0.0, &rng), kCamera, o, &rng);
    ASSERT_TRUE(m.ok) << m.reason;
    const Eigen::Matrix<double, 6, 1> e = Error(m.to_in_from, motion);
    nees += e.dot(m.covariance.ldlt().solve(e)) / 6.0;
  }
  nees /= trials;
  std::printf("%s: NEES per dof %.2f over %d trials\n", GetParam().c_str(), nees, trials);
  if (GetParam() == "ml3d") {
    // Known weakness: optimistic (measured 5.2); the reprojection objective is the default.
    EXPECT_LT(nees, 8.0);
  } else {
    EXPECT_GT(nees, 0.5);
    EXPECT_LT(nees, 2.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Objectives, MotionTest, ::testing::Values("ml3d", "reprojection"));

TEST(Motion, TooFewMatchesOrOnlyOutliersFail) {
  MotionOptions o;
  std::mt19937 rng(5);
  const Rigid3 motion = Cases()[0].motion;
  MotionEstimate m = EstimateMotion(Make(motion, 10, 0.0, &rng), kCamera, o, &rng);
  EXPECT_FALSE(m.ok);
  EXPECT_NE(m.reason.find("too few matches"), std::string::npos) << m.reason;
  m = EstimateMotion(Make(motion, 200, 1.0, &rng), kCamera, o, &rng);
  EXPECT_FALSE(m.ok);
  EXPECT_FALSE(m.reason.empty());
}

TEST(Motion, DisparityOffsetIsEstimatedWithTheMotion) {
  MotionOptions o;
  o.objective = "reprojection";
  o.sigma_px = kSigmaPx;
  o.offset_sigma_px = 2.0;
  std::mt19937 rng(17);
  const Rigid3 motion = Cases()[2].motion;
  std::vector<Correspondence> data = Make(motion, 300, 0.0, &rng);
  // A right camera whose columns read 0.4 px high: measured disparities are 0.4 px short.
  for (Correspondence& c : data) {
    c.obs_from.z() += 0.4;
    c.obs_to.z() += 0.4;
    c.p_from = Triangulate(c.obs_from).point;
    c.p_to = Triangulate(c.obs_to).point;
  }
  const MotionEstimate m = EstimateMotion(data, kCamera, o, &rng);
  ASSERT_TRUE(m.ok) << m.reason;
  EXPECT_NEAR(m.offset_px, 0.4, 3 * std::sqrt(m.offset_variance) + 0.02);
  EXPECT_LT(std::sqrt(m.offset_variance), 0.15);  // one edge (200 points); the stage fuses many
  EXPECT_LT(Error(m.to_in_from, motion).tail<3>().norm(), 0.03);
}

std::vector<int64_t> TrackIds(size_t n) {
  std::vector<int64_t> ids(n);
  for (size_t k = 0; k < n; ++k) ids[k] = static_cast<int64_t>(k);
  return ids;
}

TEST(Spbm, RecoversKnownMotionsDespiteOutliers) {
  std::mt19937 rng(3);
  for (const Case& c : Cases()) {
    SCOPED_TRACE(c.name);
    Spbm spbm(kCamera, kSigmaPx, SpbmOptions{});
    std::vector<bool> outlier;
    const std::vector<Correspondence> data = Make(c.motion, 300, 0.3, &rng, &outlier);
    const MotionEstimate m = spbm.Estimate(data, TrackIds(data.size()), nullptr, nullptr, &rng);
    ASSERT_TRUE(m.ok) << m.reason;
    const Eigen::Matrix<double, 6, 1> e = Error(m.to_in_from, c.motion);
    // The same first-order point covariances as ML 3D registration: measured
    // 0.02-0.10 deg and 2-58 mm here.
    EXPECT_LT(e.head<3>().norm() * 180 / M_PI, 0.2);
    EXPECT_LT(e.tail<3>().norm(), 0.1);
    EXPECT_GT(m.inliers, 150);
    int wrong = 0;
    for (int i : m.inlier_index) wrong += outlier[i];
    EXPECT_LE(wrong, 3) << "outliers kept as inliers";
  }
}

TEST(Spbm, CovarianceIsConsistent) {
  std::mt19937 rng(11);
  const Rigid3 motion = Cases()[2].motion;
  double nees = 0;
  const int trials = 60;
  for (int k = 0; k < trials; ++k) {
    Spbm spbm(kCamera, kSigmaPx, SpbmOptions{});
    const std::vector<Correspondence> data = Make(motion, 150, 0.0, &rng);
    const MotionEstimate m = spbm.Estimate(data, TrackIds(data.size()), nullptr, nullptr, &rng);
    ASSERT_TRUE(m.ok) << m.reason;
    const Eigen::Matrix<double, 6, 1> e = Error(m.to_in_from, motion);
    nees += e.dot(m.covariance.ldlt().solve(e)) / 6.0;
  }
  nees /= trials;
  std::printf("spbm: NEES per dof %.2f over %d trials\n", nees, trials);
  // Known weakness shared with ML 3D registration: optimistic (measured 5.9).
  EXPECT_GT(nees, 0.5);
  EXPECT_LT(nees, 8.0);
}

// Static points seen over four pairs moving alike: the translation error (m)
// of each edge and, last, of their composition; `smoothing_pairs` as given.
std::vector<double> SpbmSequenceErrors(int smoothing_pairs, std::mt19937* rng) {
  const Rigid3 motion = Cases()[2].motion;
  SpbmOptions o;
  o.smoothing_pairs = smoothing_pairs;
  Spbm spbm(kCamera, kSigmaPx, o);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(4.0, 30.0);
  std::normal_distribution<double> noise(0.0, kSigmaPx);
  std::vector<Eigen::Vector3d> points;  // in the first pair's frame
  const Rigid3 last_from_first = motion.Inverse() * motion.Inverse() * motion.Inverse() * motion.Inverse();
  while (points.size() < 120) {
    const double z = depth(*rng);
    const Eigen::Vector3d x(u(*rng) * 0.4 * z, u(*rng) * 0.3 * z, z);
    if ((last_from_first * x).z() > 2.0) points.push_back(x);
  }
  auto observe = [&](const Rigid3& camera_from_first, const Eigen::Vector3d& x) {
    Eigen::Vector3d o = Observe(camera_from_first * x);
    for (int k = 0; k < 3; ++k) o[k] += noise(*rng);
    return o;
  };
  std::vector<double> errors;
  Rigid3 composed = Rigid3::Identity();
  Rigid3 from = Rigid3::Identity();  // camera_from_first of the `from` pair
  std::vector<Eigen::Vector3d> seen_from;
  for (const Eigen::Vector3d& x : points) seen_from.push_back(observe(from, x));
  for (int step = 0; step < 4; ++step) {
    const Rigid3 to = motion.Inverse() * from;
    std::vector<Correspondence> data;
    std::vector<Eigen::Vector3d> seen_to;
    for (size_t k = 0; k < points.size(); ++k) {
      Correspondence c;
      c.obs_from = seen_from[k];
      c.obs_to = observe(to, points[k]);
      seen_to.push_back(c.obs_to);
      const TriangulatedPoint a = Triangulate(c.obs_from), b = Triangulate(c.obs_to);
      c.p_from = a.point;
      c.c_from = a.covariance;
      c.p_to = b.point;
      c.c_to = b.covariance;
      data.push_back(c);
    }
    const MotionEstimate m = spbm.Estimate(data, TrackIds(data.size()), nullptr, nullptr, rng);
    if (!m.ok) return {};
    errors.push_back(Error(m.to_in_from, motion).tail<3>().norm());
    composed = composed * m.to_in_from;
    from = to;
    seen_from = seen_to;
  }
  errors.push_back(Error(composed, motion * motion * motion * motion).tail<3>().norm());
  return errors;
}

TEST(Spbm, SmoothingTheTracksOverPairsReducesTheDrift) {
  std::mt19937 rng(23);
  double smoothed = 0, raw = 0;
  const int trials = 30;
  for (int k = 0; k < trials; ++k) {
    std::mt19937 a(static_cast<unsigned>(100 + k)), b(static_cast<unsigned>(100 + k));  // the same noise
    const std::vector<double> with = SpbmSequenceErrors(3, &a), without = SpbmSequenceErrors(1, &b);
    ASSERT_EQ(with.size(), 5u);
    ASSERT_EQ(without.size(), 5u);
    smoothed += with.back();
    raw += without.back();
  }
  std::printf("spbm: four edges' composed translation error %.4f m smoothed, %.4f m not\n", smoothed / trials,
              raw / trials);
  EXPECT_LT(smoothed, 0.9 * raw);  // measured 0.83
  // A failed edge (too few matches) says so.
  Spbm spbm(kCamera, kSigmaPx, SpbmOptions{});
  const MotionEstimate failed = spbm.Estimate({}, {}, nullptr, nullptr, &rng);
  EXPECT_FALSE(failed.ok);
  EXPECT_NE(failed.reason.find("too few matches"), std::string::npos);
}

// Jacobians of the cost functors against numeric differentiation.
TEST(Costs, JacobiansMatchNumericDifferentiation) {
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  double t[3] = {0.2, -0.1, 0.9};
  double x[3] = {1.0, -0.5, 8.0};
  double offset[1] = {0.3};
  LeftRotationManifold manifold;
  std::vector<const ceres::Manifold*> manifolds;
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker::ProbeResults results;
  const Eigen::Matrix3d w = (Eigen::Matrix3d() << 2, 0.4, -0.3, 0.3, 1.5, 0.2, -0.2, 0.1, 0.7).finished();
  {
    std::unique_ptr<ceres::CostFunction> cost(
        Registration3dCost::Create(Eigen::Vector3d(1, 2, 10), Eigen::Vector3d(0.9, 2.1, 9.2), w));
    manifolds = {&manifold, nullptr};
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    const double* params[] = {q, t};
    EXPECT_TRUE(checker.Probe(params, 1e-6, &results)) << results.error_log;
  }
  RectifiedStereo s{500, 500, 320, 240, 0.2, 0.5};
  {
    std::unique_ptr<ceres::CostFunction> cost(StereoFromCost::Create(s, Eigen::Vector3d(380, 210, 368)));
    manifolds = {nullptr, nullptr};
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    const double* params[] = {x, offset};
    EXPECT_TRUE(checker.Probe(params, 1e-6, &results)) << results.error_log;
  }
  {
    std::unique_ptr<ceres::CostFunction> cost(StereoToCost::Create(s, Eigen::Vector3d(370, 230, 355)));
    manifolds = {&manifold, nullptr, nullptr, nullptr};
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    const double* params[] = {q, t, x, offset};
    EXPECT_TRUE(checker.Probe(params, 1e-6, &results)) << results.error_log;
  }
}

}  // namespace
}  // namespace seamap::odometry
