#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "seamap/core/command.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/graph/bundle_adjustment.h"
#include "seamap/graph/pose_graph.h"
#include "seamap/tools/bench.h"

namespace seamap {

void AddOptimizeGraphCommand(CLI::App* app) {
  struct Args {
    PoseGraphOptions options;
    std::string input, output, covariances;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "optimize-graph", "Optimise a g2o pose graph (2-D or 3-D): chordal initialisation, then Levenberg-Marquardt");
  // The paths are arguments, not tunables with a default: plain options.
  sub->add_option("input", a->input, "The pose graph (g2o: VERTEX_SE2/EDGE_SE2 or VERTEX_SE3:QUAT/EDGE_SE3:QUAT)")
      ->required();
  sub->add_option("--output", a->output, "Where to write the optimised graph (g2o)")->required();
  // A path, whose presence sets PoseGraphOptions::covariances (no row): a plain option.
  sub->add_option("--covariances", a->covariances,
                  "Also write each pose's marginal covariance here (CSV: id, then the upper triangle; 3-D over "
                  "rx ry rz tx ty tz, 2-D over theta x y)");
  // The tunables: a flag per row of PoseGraphOptions::Table(), and --config.
  OnTableCommand(sub, &a->options, [a] {
    Timer total;
    PoseGraph graph = ReadG2o(a->input);
    a->options.covariances = !a->covariances.empty();
    const PoseGraphSummary s = OptimizePoseGraph(a->options, a->input, &graph);
    if (!a->covariances.empty()) {
      AtomicFile file(a->covariances);
      const int m = graph.dimension == 3 ? 6 : 3;
      file.stream() << "id";
      for (int r = 0; r < m; ++r)
        for (int c = r; c < m; ++c) file.stream() << ",c_" << r << "_" << c;
      file.stream() << "\n";
      for (size_t k = 0; k < graph.vertices.size(); ++k) {
        file.stream() << graph.vertices[k].id;
        for (int r = 0; r < m; ++r)
          for (int c = r; c < m; ++c) file.stream() << fmt::format(",{:.17g}", s.covariances[k](r, c));
        file.stream() << "\n";
      }
      file.Commit();
    }
    WriteG2o(graph, a->output);
    const nlohmann::json j = {{"input", a->input},
                              {"poses", s.poses},
                              {"edges", s.edges},
                              {"objective", a->options.objective},
                              {"given_objective", s.given_objective},
                              {"initialized_objective", s.initialized_objective},
                              {"final_objective", s.final_objective},
                              {"sesync_objective", SeSyncObjective(graph)},
                              {"full_objective", FullObjective(graph)},
                              {"repaired_information", s.repaired_information},
                              {"robust", a->options.robust},
                              {"downweighted_edges", s.downweighted_edges},
                              {"iterations", s.iterations},
                              {"initialization_s", s.initialization_s},
                              {"refinement_s", s.refinement_s},
                              {"covariance_s", s.covariance_s},
                              {"total_s", total.ElapsedSeconds()},
                              {"termination", s.termination}};
    spdlog::info("{}: {} poses, {} edges; {} objective {:.6g} (given) -> {:.6g} (initialised) -> {:.6g} in {} "
                 "iterations; {:.2f} s + {:.2f} s",
                 a->input, s.poses, s.edges, a->options.objective, s.given_objective, s.initialized_objective,
                 s.final_objective, s.iterations, s.initialization_s, s.refinement_s);
    std::cout << j.dump(2) << std::endl;
  });
}

}  // namespace seamap

namespace seamap {

void AddBundleAdjustBalCommand(CLI::App* app) {
  struct Args {
    BundleAdjustmentOptions options;
    std::string input;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "bundle-adjust-bal", "Bundle-adjust a BAL problem file (benchmark): initial and final cost, iterations, time");
  // A path, not a tunable with a default: a plain option.
  sub->add_option("input", a->input, "The BAL problem (text)")->required();
  // The tunables: a flag per row of BundleAdjustmentOptions::Table(), and --config.
  OnTableCommand(sub, &a->options, [a] {
    Timer total;
    BalProblem problem = ReadBal(a->input);
    const BundleAdjustmentSummary s = AdjustBundle(a->options, &problem);
    const nlohmann::json j = {{"input", a->input},
                              {"cameras", problem.cameras.size()},
                              {"points", problem.points.size()},
                              {"observations", problem.observations.size()},
                              {"solver", s.solver},
                              {"initial_cost", s.initial_cost},
                              {"final_cost", s.final_cost},
                              {"iterations", s.iterations},
                              {"solve_s", s.solve_s},
                              {"total_s", total.ElapsedSeconds()},
                              {"termination", s.termination}};
    spdlog::info("{}: {} cameras, {} points, {} observations; cost {:.6g} -> {:.6g} in {} iterations ({}), {:.2f} s",
                 a->input, problem.cameras.size(), problem.points.size(), problem.observations.size(), s.initial_cost,
                 s.final_cost, s.iterations, s.solver, s.solve_s);
    std::cout << j.dump(2) << std::endl;
  });
}

}  // namespace seamap
