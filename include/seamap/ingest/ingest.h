// `seamap ingest`: reads a survey (mission folder, ACFR stereo_pose_est.data
// folder or KITTI odometry sequence), validates it, and writes the pose priors,
// image list, rig and origin/CRS to OUT/work/ingest plus the prior trajectory
// product to OUT/products.
#pragma once

#include <limits>
#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/workspace.h"

namespace seamap {

struct IngestOptions {
  // Mission folder, ACFR folder or KITTI sequence folder (detected from contents).
  std::string mission;
  // Use the USBL/GPS fixes to correct dead reckoning (false: pure DR priors).
  bool use_fixes = true;
  // Check that every image exists, is readable and has the calibrated size.
  bool check_images = true;
  // Which navigation of a mission folder to use: auto (the raw sensors when
  // mission.yaml lists them, else the logged solution), sensors or solution.
  std::string navigation = "auto";
  // Fixes whose squared Mahalanobis distance from the filter's prediction
  // exceeds this are rejected (chi-square, 2 dof; 11.83 = 0.9973, "3 sigma"; > 0).
  double fix_gate_chi2 = 11.83;
  // Raw sensors: a gap between samples longer than this is reported (s, > 0).
  double max_gap_s = 5.0;
  // 1-sigma horizontal error of the start of a logged DR solution or of
  // navigation.initial_position (m, > 0).
  double initial_sigma_h_m = 1.0;
  // ACFR layout only: 1-sigma of the imported SLAM poses (m, rad; > 0).
  double acfr_sigma_h_m = 1.0;
  double acfr_sigma_depth_m = 0.1;
  double acfr_sigma_angle_rad = 0.01;

  bool Check(std::string* why) const;
  // The run-config keys of these options (section "ingest"; MISSION is not one).
  void Bind(OptionTable* table);
};

struct IngestSummary {
  MissionSource source = MissionSource::kMission;
  int num_pairs = 0;
  int num_fixes_used = 0;
  double distance_m = 0.0;         // dead-reckoned path length over the image span
  double mean_sigma_h_m = 0.0;     // mean horizontal 1-sigma of the priors
  double max_sigma_h_m = 0.0;
  double wall_time_s = 0.0;
};

// Throws InputError/IoError on bad input; on error nothing is left in OUT.
IngestSummary RunIngest(const IngestOptions& options, const Workspace& workspace);

// Reads and validates the survey exactly as RunIngest does, writes nothing
// (for `seamap run` to stop before starting any job). Returns the pair count.
int CheckIngestInput(const IngestOptions& options);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap ingest` on the main command line.
void AddIngestCommand(CLI::App* app);
}  // namespace seamap
