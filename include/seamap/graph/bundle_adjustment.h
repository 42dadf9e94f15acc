// Bundle adjustment of problems in the BAL format (Agarwal et al., "Bundle
// Adjustment in the Large", ECCV 2010), the standard benchmark of bundle
// adjusters: cameras of 9 parameters (angle-axis rotation, translation,
// focal length, radial k1, k2; P = R X + t, p = -P / P.z,
// p' = f (1 + k1 |p|^2 + k2 |p|^4) p) and points, refined in Ceres on the
// reprojection error with the points eliminated (Schur complement).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/core/options.h"

namespace seamap {

struct BalProblem {
  struct Observation {
    int camera = 0, point = 0;
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // origin at the image centre, y up
  };
  std::vector<Observation> observations;
  std::vector<Eigen::Matrix<double, 9, 1>> cameras;
  std::vector<Eigen::Vector3d> points;
};

// Throws InputError (file, line, what was expected) on a malformed file.
BalProblem ReadBal(const std::string& path);

// Options: the table in stages/core/graph/bundle_adjustment.cc (`seamap bundle-adjust-bal --help`).
struct BundleAdjustmentOptions {
  std::string solver, loss;
  double loss_scale_px;
  int max_iterations;
  double function_tolerance;
  int threads;

  BundleAdjustmentOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct BundleAdjustmentSummary {
  std::string solver;  // the one used
  double initial_cost = 0, final_cost = 0;  // Ceres' cost: half the sum of squared residuals (px^2)
  int iterations = 0;
  double solve_s = 0;
  std::string termination;
};

// Refines the cameras and points in place.
BundleAdjustmentSummary AdjustBundle(const BundleAdjustmentOptions& options, BalProblem* problem);

}  // namespace seamap
