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

// Options: the table in stages/ingest/ingest.cc (`seamap ingest --help`, configs/default.yaml).
struct IngestOptions {
  // Mission folder, ACFR folder or KITTI sequence folder (detected from contents):
  // the command line's MISSION, not a config key (no row).
  std::string mission;
  bool use_fixes, check_images;
  std::string navigation, outside_root, on_bad_image, on_bad_record;
  double max_speed_mps, max_bad_records, max_skipped_images, blank_contrast, saturated_fraction, min_epipolar_fraction,
      epipolar_tolerance_px, max_range_ratio;
  double fix_gate_chi2, max_gap_s, initial_sigma_h_m, acfr_sigma_h_m, acfr_sigma_depth_m, acfr_sigma_angle_rad;
  int threads;

  IngestOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct IngestSummary {
  MissionSource source = MissionSource::kMission;
  int num_pairs = 0;
  int num_fixes_used = 0;
  double distance_m = 0.0;      // dead-reckoned path length over the image span
  double mean_sigma_h_m = 0.0;  // mean horizontal 1-sigma of the priors
  double max_sigma_h_m = 0.0;
  double wall_time_s = 0.0;
};

// Throws InputError/IoError on bad input; on error nothing is left in OUT.
IngestSummary RunIngest(const IngestOptions& options, const Workspace& workspace);

// Reads and validates the survey as RunIngest does but reads only the
// images' headers (ingest, the run's first job, decodes them), writes nothing
// (for `seamap run` to stop before starting any job). Returns the pair count.
int CheckIngestInput(const IngestOptions& options);

}  // namespace seamap
