#include <memory>

#include "seamap/core/command.h"
#include "seamap/simulate/simulate.h"

namespace seamap {

void AddSimulateCommand(CLI::App* app) {
  struct Args {
    SimulateOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand("simulate", "Simulate a seafloor stereo survey: a mission folder plus ground truth (gt/)");
  // A required path without a default, not a tunable: a plain option.
  sub->add_option("--out", a->options.out, "Mission folder to write (an earlier simulated survey there is replaced)")
      ->required();
  // uint64_t, which option tables (bool, int, double, text) cannot hold: a plain option.
  sub->add_option("--seed", a->options.seed, "Random seed; the same seed gives the same survey")->capture_default_str();
  // A flag that takes no value: a plain option.
  sub->add_flag("!--no-images", a->options.render_images, "Skip rendering (navigation and ground truth only)");
  // The tunables: a flag per row of SimulateOptions::Table(), and --config.
  OnTableCommand(sub, &a->options, [a] {
    RunSimulate(a->options);
  });
}

}  // namespace seamap
