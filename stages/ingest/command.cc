#include "seamap/core/command.h"
#include "seamap/ingest/ingest.h"

namespace seamap {

void AddIngestCommand(CLI::App* app) {
  auto options = std::make_shared<IngestOptions>();
  auto out = std::make_shared<std::string>();
  CLI::App* sub = app->add_subcommand(
      "ingest", "Read and validate a survey (mission folder, ACFR folder or KITTI sequence); write pose priors");
  sub->add_option("MISSION", options->mission, "Mission folder, ACFR folder or KITTI odometry sequence folder")->required();
  sub->add_option("--out", *out, "Output folder OUT (writes OUT/work/ingest and OUT/products)")->required();
  sub->add_flag("!--no-fixes", options->use_fixes, "Ignore USBL/GPS fixes (pure dead-reckoning priors)");
  sub->add_flag("!--no-check-images", options->check_images, "Do not open every image to check it");
  sub->add_option("--drift-per-m", options->drift_per_m,
                  "Horizontal DR error growth, 1-sigma per metre travelled [0, 1] (default: mission heading sigma)");
  sub->add_option("--initial-sigma-h", options->initial_sigma_h_m, "1-sigma of the navigation start position (m)")
      ->capture_default_str();
  sub->add_option("--acfr-sigma-h", options->acfr_sigma_h_m, "ACFR layout: 1-sigma of imported positions (m)")
      ->capture_default_str();
  sub->callback([options, out] {
    CheckOptionsOrThrow(*options);
    RunIngest(*options, Workspace(*out));
  });
}

}  // namespace seamap
