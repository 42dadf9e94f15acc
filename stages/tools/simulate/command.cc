#include "seamap/core/command.h"
#include "seamap/simulate/simulate.h"

namespace seamap {

void AddSimulateCommand(CLI::App* app) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* sub = app->add_subcommand("simulate", "Simulate a seafloor stereo survey: a mission folder plus ground truth (gt/)");
  sub->add_option("--out", options->out, "Mission folder to write (an earlier simulated survey there is replaced)")->required();
  sub->add_option("--preset", options->preset, "tiny (~30 pairs) | small (~200) | medium (~1000)")
      ->capture_default_str();
  sub->add_option("--seed", options->seed, "Random seed; the same seed gives the same survey")->capture_default_str();
  sub->add_option("--threads", options->threads, "Render threads (0 = all cores)")->capture_default_str();
  sub->add_flag("!--no-images", options->render_images, "Skip rendering (navigation and ground truth only)");
  sub->add_option("--usbl-sigma-h-m", options->usbl_sigma_h_m, "USBL fix 1-sigma per horizontal axis (m)")
      ->capture_default_str();
  sub->add_option("--usbl-period-s", options->usbl_period_s, "Mean interval between USBL fixes (s)")->capture_default_str();
  sub->add_option("--usbl-outlier-rate", options->usbl_outlier_rate, "Fraction of USBL fixes with a gross 8-20 m error")
      ->capture_default_str();
  sub->add_option("--ring-cameras", options->ring_cameras,
                  "Also a ring of N monocular cameras looking outwards and down (0 = none, 3..12)")
      ->capture_default_str();
  sub->callback([options] {
    CheckOptionsOrThrow(*options);
    RunSimulate(*options);
  });
}

}  // namespace seamap
