// `seamap odometry --out OUT` (after `seamap ingest`): stereo visual odometry
// between consecutive pairs, each edge with its 6x6 covariance, plus the
// feature tracks for bundle adjustment and the odometry-only trajectory.
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/odometry/odometry.cc (`seamap odometry --help`, configs/default.yaml).
struct OdometryOptions {
  std::string features, rescue_features;
  double rescue_below_fraction;
  std::string objective, loss;
  double loss_scale;
  int max_features, bucket_px, per_bucket, fast_threshold;
  double min_disparity_px, max_disparity_px, sigma_px, disparity_offset_px;
  bool estimate_disparity_offset;
  int window_size, window_max_points;
  double window_offset_sigma_px;
  int ransac_iterations;
  double inlier_chi2;
  int min_inliers;
  bool use_navigation;
  double nav_sigma_m, nav_sigma_fraction, nav_sigma_rad, nav_gate_chi2;

  OdometryOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct OdometrySummary {
  int num_pairs = 0;
  int num_ok = 0, num_failed = 0, num_inconsistent = 0;
  int rescued = 0;  // pairs whose tracking failed, matched again with descriptors
  double mean_inliers = 0.0;
  double disparity_offset_px = 0.0, disparity_offset_sigma_px = 0.0;  // the final estimate (sigma 0: unknown)
  double wall_time_s = 0.0;
  // Summed per part; decoding and the window adjustment overlap the rest.
  double decode_s = 0.0, frontend_s = 0.0, motion_s = 0.0, window_s = 0.0;
};

// Throws InputError/IoError when ingest's outputs are missing or bad; nothing
// is left half-written.
OdometrySummary RunOdometry(const OdometryOptions& options, const Workspace& workspace);

}  // namespace seamap
