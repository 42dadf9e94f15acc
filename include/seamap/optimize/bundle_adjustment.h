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

struct BundleAdjustmentOptions {
  // auto: dense_schur up to 200 cameras (the reduced camera system is small
  // and dense), sparse_schur above; or sparse_schur | dense_schur |
  // iterative_schur (conjugate gradients, Schur-Jacobi preconditioner).
  std::string solver = "auto";
  std::string loss = "none";  // none | huber | cauchy
  double loss_scale_px = 1.0;
  int max_iterations = 100;
  double function_tolerance = 1e-6;
  int threads = 1;

  bool Check(std::string* why) const;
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
