// `seamap optimize`: the mission's pose graph (navigation factors, visual
// odometry, the accepted loop closures) optimised once more with its final
// covariances, written as the trajectory product (replacing the
// navigation's), the poses' full covariances and the graph in g2o format.
#pragma once

#include <string>

#include "seamap/formats/workspace.h"
#include "seamap/graph/mission_graph.h"

namespace seamap {

struct OptimizeSummary {
  int poses = 0, loops = 0, loops_downweighted = 0, iterations = 0;
  int bridged = 0;  // rows of the trajectory product for pairs ingest skipped
  double solve_s = 0, covariance_s = 0, wall_time_s = 0;
};

// After `seamap loops`: reads the ingest, odometry and loop files of the
// workspace and writes OUT/products/trajectory.csv, trajectory.geojson,
// graph.g2o and OUT/work/optimize/{poses.csv,manifest.json}. Throws
// InputError when a pose is left unconstrained.
OptimizeSummary RunOptimize(const OptimizeOptions& options, const Workspace& workspace);

}  // namespace seamap
