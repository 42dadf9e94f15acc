// Marginal covariances of a solved Ceres problem without a QR of the whole
// problem: the points are Schur-complemented out block by block, the reduced
// system is factored by CHOLMOD (simplicial LDL', fill-reducing ordering) and
// inverted on its factor's pattern only (the Takahashi recursion). That
// pattern holds every diagonal block and the cross blocks asked for, so the
// cost follows the factor's fill, not the square of the problem.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace ceres {
class Problem;
}

namespace seamap {

// The covariance of each of `wanted` (pairs of parameter blocks; each matrix
// tangent size by tangent size, zero where a block is constant) at the
// problem's current values, with its loss functions applied: what
// ceres::Covariance gives. `eliminated` says which blocks to
// Schur-complement first (a bundle adjustment's points: no residual joins two
// of them); every other non-constant block is kept in the reduced system.
// Throws Error naming `source` when the information is singular (a direction
// that nothing constrains) or a residual joins two eliminated blocks.
std::vector<Eigen::MatrixXd> MarginalCovariances(ceres::Problem& problem,
                                                 const std::function<bool(const double*)>& eliminated,
                                                 const std::vector<std::pair<const double*, const double*>>& wanted,
                                                 const std::string& source);

}  // namespace seamap
