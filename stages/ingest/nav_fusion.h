// Navigation fusion for ingest: dead-reckoning increments (from raw DVL and
// attitude logs, or from a logged DR solution) fused with absolute fixes by an
// extended Kalman filter and a Rauch-Tung-Striebel smoother. The state is the
// horizontal position, the compass error (bias and one-cycle deviation) and
// the DVL scale error; fixes are gated by their Mahalanobis distance.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/formats/mission.h"
#include "seamap/nav/navigation.h"

namespace seamap::ingest {

// Dead reckoning on a time grid (the DVL's or the DR solution's samples), in local NED.
struct DeadReckoning {
  std::vector<double> time_s;
  // Horizontal displacement from sample k to k+1 computed with the measured
  // heading (size n-1), and its white 1-sigma per axis (velocity noise, gaps).
  std::vector<Eigen::Vector2d> increment_ne_m;
  std::vector<double> increment_sigma_m;
  std::vector<Eigen::Vector3d> rpy_rad;  // measured vehicle attitude at each sample
  std::vector<double> depth_m;           // vehicle depth at each sample
  std::vector<double> altitude_m;        // NaN where unknown
  Eigen::Vector2d start_ne_m = Eigen::Vector2d::Zero();  // DR position of sample 0, when the log gives one
  bool has_start = false;
};

// An absolute horizontal fix of the vehicle origin (lever arm removed).
struct NavFix {
  double time_s = 0.0;
  Eigen::Vector2d position_ne_m = Eigen::Vector2d::Zero();
  double depth_m = 0.0;
  double sigma_h_m = 1.0;
  std::string where;  // "FILE:LINE" for messages
};

struct FusionOptions {
  NavSigma sigma;
  bool use_fixes = true;
  double gate_chi2 = 11.83;                // chi-square, 2 dof, 0.9973 ("3 sigma")
  double bias_random_walk_rad = 1e-4;      // compass bias random walk, rad per sqrt(s)
  // Start: the DR's own start (has_start) with this 1-sigma, else the fixes.
  double initial_sigma_h_m = 1.0;
};

struct FixDecision {
  NavFix fix;
  Eigen::Vector2d innovation_ne_m = Eigen::Vector2d::Zero();  // fix minus the filter's prediction
  double mahalanobis2 = 0.0;
  bool accepted = false;
};

// A navigation sample (its heading corrected by the estimated compass error)
// with its covariance.
struct FusedSample : NavSample {
  // Over north, east, depth, roll, pitch, heading (m, rad).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
};

struct FusionResult {
  std::vector<FusedSample> samples;          // smoothed, one per DR sample
  std::vector<Eigen::Vector2d> dr_ne_m;      // dead reckoning alone, from the same start
  std::vector<FixDecision> fixes;
  int num_accepted = 0, num_rejected = 0;
  // Estimated compass error coefficients (b0, bc, bs) and DVL scale error, with 1-sigma.
  Eigen::Vector4d error_model = Eigen::Vector4d::Zero(), error_model_sigma = Eigen::Vector4d::Zero();
  double distance_m = 0.0;                   // path length of the solution
};

// Fuses `dr` with `fixes` (time-sorted). Throws InputError when there is no
// start position (no DR start and no fix). The first fixes start the filter
// when the DR has no start: the median of the first five, each moved back
// along the DR, so that one outlier cannot.
FusionResult FuseNavigation(const DeadReckoning& dr, const std::vector<NavFix>& fixes, const FusionOptions& options,
                            const std::string& source);

}  // namespace seamap::ingest
