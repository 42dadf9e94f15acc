// `seamap simulate`: a seafloor survey simulator. Writes a mission folder in
// the documented format plus ground truth (gt/: exact poses, true DEM).
#pragma once

#include <cstdint>
#include <string>

#include "seamap/core/options.h"

namespace seamap {
namespace sim {

// The USBL's quality (the rows usbl_* of SimulateOptions' table): 1-sigma
// per horizontal axis, mean interval between fixes and the fraction of
// gross outliers.
struct UsblSpec {
  double sigma_h_m, period_s, outlier_rate;
};

}  // namespace sim

// Options: the table in stages/tools/simulate/simulate.cc (`seamap simulate --help`)
// holds the tunables; the output folder, the seed and --no-images are
// command-line arguments only (no rows).
struct SimulateOptions {
  std::string out;             // mission folder to create; an earlier simulated survey there is replaced
                               // (any other non-empty folder is refused)
  std::string preset;
  int lines;                   // 0: the preset's
  double line_length_m;        // 0: the preset's
  uint64_t seed = 1;           // same seed -> same files
  int threads;
  bool render_images = true;   // false: navigation and ground truth only (fast)
  sim::UsblSpec usbl;
  int ring_cameras;

  SimulateOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct SimulateSummary {
  int num_pairs = 0;
  double path_length_m = 0.0;
  double final_drift_m = 0.0;      // DR horizontal error at the end (no fixes)
  double max_drift_m = 0.0;
  double drift_fraction = 0.0;     // final_drift_m / path_length_m
  int num_fixes = 0;
  double relief_m = 0.0;           // max - min seafloor depth over the survey area
  double wall_time_s = 0.0;
};

SimulateSummary RunSimulate(const SimulateOptions& options);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap simulate` on the main command line.
void AddSimulateCommand(CLI::App* app);
}  // namespace seamap
