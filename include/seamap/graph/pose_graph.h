// Pose-graph optimisation (Ceres, SuiteSparse CHOLMOD): a global
// initialisation by the chordal relaxation (rotations by linear least squares
// over unconstrained matrices, projected onto the rotations, then the
// translations by linear least squares), refined by Levenberg-Marquardt on
// one of two objectives:
//   sesync: SE-Sync's maximum-likelihood objective with isotropic weights,
//     F = sum kappa ||R_j - R_i R_ij||_F^2 + tau ||t_j - t_i - R_i t_ij||^2,
//     kappa and tau from each information matrix as SE-Sync's reader derives
//     them (2-D: kappa = I_theta, tau = 2 / tr(I_tt^-1); 3-D: tau =
//     3 / tr(I_tt^-1), kappa = 3 / (2 tr(I_RR^-1)));
//   full: g2o's chi-square with the full information matrices (the error as
//     g2o defines it: translation and the error quaternion's vector part;
//     2-D: x, y, theta), where a matrix that is not positive definite is
//     repaired (its eigenvalues clamped) with a warning.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/core/options.h"
#include "seamap/formats/pose_graph.h"

namespace seamap {

// Options: the table in stages/core/graph/pose_graph.cc (`seamap optimize-graph --help`).
struct PoseGraphOptions {
  std::string objective, initialization;
  int max_iterations;
  double function_tolerance;
  int threads;
  std::string robust;
  double dcs_phi;
  // Marginal covariance of every pose at the optimum (Ceres' covariance on
  // SuiteSparse QR), the gauge poses' zero. Not a row: the caller asks for
  // them with where it writes them (seamap optimize-graph --covariances FILE).
  bool covariances = false;

  PoseGraphOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct PoseGraphSummary {
  int poses = 0, edges = 0;
  int repaired_information = 0;  // full: information matrices that were not positive definite
  double given_objective = 0;        // the objective at the file's vertices (after chaining)
  double initialized_objective = 0;  // after the initialisation
  double final_objective = 0;
  int iterations = 0;
  int downweighted_edges = 0;  // dcs: edges whose final weight s^2 is below 0.25
  double initialization_s = 0, refinement_s = 0, covariance_s = 0;
  std::string termination;
  // covariances: per vertex (graph->vertices' order after the optimisation),
  // 3-D 6x6 over (rx ry rz tx ty tz) with the rotation perturbed on the left
  // in the world frame and the position additive; 2-D 3x3 over (theta, x, y).
  // Under the full objective they are the poses' uncertainty; under sesync,
  // that of its isotropic model.
  std::vector<Eigen::MatrixXd> covariances;
};

// The objective of the graph at its vertices (every edge's vertices present).
double SeSyncObjective(const PoseGraph& graph);
double FullObjective(const PoseGraph& graph);

// Optimises the vertices in place; vertices that edges name but the file
// lacks are added. The first vertex (or the FIX ones) holds the gauge.
// Throws InputError (with the graph's `source` name) when the edges do not
// connect every vertex.
PoseGraphSummary OptimizePoseGraph(const PoseGraphOptions& options, const std::string& source, PoseGraph* graph);

}  // namespace seamap
