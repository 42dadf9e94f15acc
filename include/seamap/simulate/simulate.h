// `seamap simulate`: a seafloor survey simulator. Writes a mission folder in
// the documented format plus ground truth (gt/: exact poses, true DEM).
#pragma once

#include <cstdint>
#include <string>

namespace seamap {

struct SimulateOptions {
  std::string out;             // mission folder to create; an earlier simulated survey there is replaced
                               // (any other non-empty folder is refused)
  std::string preset = "small";  // tiny (~30 pairs) | small (~200) | medium (~1000)
  uint64_t seed = 1;           // same seed -> same files
  int threads = 0;             // render threads; 0 = all cores
  bool render_images = true;   // false: navigation and ground truth only (fast)
  double usbl_sigma_h_m = 1.5;  // USBL fix 1-sigma per horizontal axis (m, > 0)
  double usbl_period_s = 15.0;  // mean interval between USBL fixes (s, > 0; each uniform in [2/3, 4/3] of it)
  double usbl_outlier_rate = 1.0 / 12.0;  // fraction of fixes with a gross 8-20 m error, [0, 0.5]
  // Monocular cameras in a ring looking outwards and down (Ladybug-style),
  // synchronised with the stereo pair: 0 (none) or 3..12.
  int ring_cameras = 0;

  bool Check(std::string* why) const;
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
