// The navigation smoother on synthetic dead reckoning drawn from its own error
// model: accuracy against truth, covariance honesty (Monte Carlo NEES),
// outlier gating and the robust start from fixes.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "nav_fusion.h"
#include "seamap/core/error.h"

namespace seamap::ingest {
namespace {

struct Synthetic {
  DeadReckoning dr;
  std::vector<NavFix> fixes;
  std::vector<Eigen::Vector2d> truth;
  std::vector<bool> outlier;
};

// A lawnmower at 0.5 m/s sampled at 5 Hz: legs north and south 20 m long,
// a compass with bias and one-cycle deviation drawn from the prior, DVL
// noise and scale error, fixes every ~10 s with 1 m noise, some outliers.
Synthetic Make(uint64_t seed, const NavSigma& sigma, double fix_sigma, bool outliers) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double b0 = sigma.heading_rad * g(rng), bc = sigma.heading_rad * g(rng), bs = sigma.heading_rad * g(rng);
  const double scale = sigma.dvl_scale * g(rng);
  Synthetic s;
  const double dt = 0.2, speed = 0.5;
  const int n = 1500;
  Eigen::Vector2d p(0, 0), dr_p(0, 0);
  const Eigen::Vector2d start_error(0.5 * g(rng), 0.5 * g(rng));
  double next_fix = 5.0;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const int leg = static_cast<int>(t * speed / 20.0);
    const double heading = (leg % 2 == 0 ? 0.0 : M_PI) + 0.3 * (leg % 3 == 2);
    const double measured = heading + b0 + bc * std::cos(heading) + bs * std::sin(heading) +
                            sigma.heading_noise_rad * g(rng);
    s.truth.push_back(p);
    s.dr.time_s.push_back(1e9 + t);
    s.dr.rpy_rad.emplace_back(0, 0, measured);
    s.dr.depth_m.push_back(10.0);
    s.dr.altitude_m.push_back(2.0);
    if (k + 1 < n) {
      const Eigen::Vector2d v_true = speed * Eigen::Vector2d(std::cos(heading), std::sin(heading));
      const Eigen::Vector2d v_meas = (1 + scale) * speed * Eigen::Vector2d(std::cos(measured), std::sin(measured)) +
                                     sigma.velocity_mps * Eigen::Vector2d(g(rng), g(rng));
      s.dr.increment_ne_m.push_back(v_meas * dt);
      s.dr.increment_sigma_m.push_back(sigma.velocity_mps * dt);
      p += v_true * dt;
    }
    if (t >= next_fix) {
      NavFix f;
      f.time_s = 1e9 + t;
      f.position_ne_m = s.truth.back() + fix_sigma * Eigen::Vector2d(g(rng), g(rng));
      const bool bad = outliers && u(rng) < 0.1;
      if (bad) f.position_ne_m += Eigen::Vector2d(10.0 + 10 * u(rng), -8.0);
      f.sigma_h_m = fix_sigma;
      f.where = "synthetic:" + std::to_string(s.fixes.size() + 1);
      s.fixes.push_back(f);
      s.outlier.push_back(bad);
      next_fix = t + 8.0 + 4.0 * u(rng);
    }
  }
  s.dr.start_ne_m = start_error;
  s.dr.has_start = true;
  return s;
}

FusionOptions Options(const NavSigma& sigma) {
  FusionOptions o;
  o.sigma = sigma;
  o.initial_sigma_h_m = 0.5;
  return o;
}

double HorizontalRms(const std::vector<FusedSample>& est, const std::vector<Eigen::Vector2d>& truth) {
  double sum = 0;
  for (size_t k = 0; k < est.size(); ++k) sum += (est[k].position_ned_m.head<2>() - truth[k]).squaredNorm();
  return std::sqrt(sum / est.size());
}

TEST(NavFusion, SmootherBeatsDeadReckoningAndItsCovarianceIsHonest) {
  NavSigma sigma;
  sigma.heading_rad = 0.015;
  double nees = 0, dr_rms = 0, fused_rms = 0;
  int samples = 0;
  const int runs = 60;
  for (int run = 0; run < runs; ++run) {
    const Synthetic s = Make(100 + run, sigma, 1.0, false);
    const FusionResult r = FuseNavigation(s.dr, s.fixes, Options(sigma), "synthetic");
    ASSERT_EQ(r.samples.size(), s.truth.size());
    EXPECT_EQ(r.num_rejected + r.num_accepted, static_cast<int>(s.fixes.size()));
    dr_rms += HorizontalRms(
        [&] {
          std::vector<FusedSample> dr(r.samples.size());
          for (size_t k = 0; k < dr.size(); ++k) dr[k].position_ned_m.head<2>() = r.dr_ne_m[k];
          return dr;
        }(),
        s.truth);
    fused_rms += HorizontalRms(r.samples, s.truth);
    for (size_t k = 0; k < r.samples.size(); k += 50) {
      const Eigen::Vector2d e = r.samples[k].position_ned_m.head<2>() - s.truth[k];
      nees += e.dot(r.samples[k].covariance.topLeftCorner<2, 2>().inverse() * e) / 2.0;
      ++samples;
    }
  }
  dr_rms /= runs;
  fused_rms /= runs;
  nees /= samples;
  EXPECT_LT(fused_rms, dr_rms / 3.0) << "DR " << dr_rms << " m, fused " << fused_rms << " m";
  // Per degree of freedom: 1 for an honest covariance (neither optimistic nor pessimistic).
  std::printf("DR %.3f m, fused %.3f m, NEES/dof %.3f\n", dr_rms, fused_rms, nees);
  EXPECT_GT(nees, 0.7);
  EXPECT_LT(nees, 1.4);
}

TEST(NavFusion, OutliersAreRejectedAndGoodFixesKept) {
  NavSigma sigma;
  int outliers = 0, rejected_outliers = 0, good = 0, rejected_good = 0;
  for (int run = 0; run < 20; ++run) {
    const Synthetic s = Make(500 + run, sigma, 1.0, true);
    const FusionResult r = FuseNavigation(s.dr, s.fixes, Options(sigma), "synthetic");
    ASSERT_EQ(r.fixes.size(), s.fixes.size());
    for (size_t i = 0; i < s.fixes.size(); ++i) {
      if (s.outlier[i]) {
        ++outliers;
        rejected_outliers += !r.fixes[i].accepted;
      } else {
        ++good;
        rejected_good += !r.fixes[i].accepted;
      }
    }
  }
  ASSERT_GT(outliers, 10);
  EXPECT_EQ(rejected_outliers, outliers);
  EXPECT_LE(rejected_good, 1 + good / 100);  // expected 0.27 %
}

TEST(NavFusion, StartsFromTheMedianOfTheFirstFixes) {
  NavSigma sigma;
  Synthetic s = Make(7, sigma, 1.0, false);
  s.dr.has_start = false;
  s.fixes[0].position_ne_m += Eigen::Vector2d(30, 30);  // the very first fix is an outlier
  const FusionResult r = FuseNavigation(s.dr, s.fixes, Options(sigma), "synthetic");
  EXPECT_FALSE(r.fixes[0].accepted);
  EXPECT_LT(HorizontalRms(r.samples, s.truth), 1.0);
}

TEST(NavFusion, NoStartAndNoFixesIsAnError) {
  NavSigma sigma;
  Synthetic s = Make(8, sigma, 1.0, false);
  s.dr.has_start = false;
  EXPECT_THROW(FuseNavigation(s.dr, {}, Options(sigma), "mission.yaml"), InputError);
}

}  // namespace
}  // namespace seamap::ingest
