// The benchmark subcommands: thin commands over the stage libraries' solvers
// and matcher, for the public benchmarks (pose graphs, BAL problems,
// Middlebury pairs). Not pipeline stages.
#pragma once

namespace CLI {
class App;
}

namespace seamap {

// `seamap optimize-graph IN.g2o --output OUT.g2o`: the pose-graph optimiser.
void AddOptimizeGraphCommand(CLI::App* app);
// `seamap bundle-adjust-bal FILE`: the bundle adjuster on a BAL problem.
void AddBundleAdjustBalCommand(CLI::App* app);
// `seamap disparity LEFT RIGHT --output DISP.tif`: one rectified pair's disparity.
void AddDisparityCommand(CLI::App* app);

}  // namespace seamap
