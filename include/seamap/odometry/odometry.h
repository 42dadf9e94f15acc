// `seamap odometry --out OUT` (after `seamap ingest`): stereo visual odometry
// between consecutive pairs, each edge with its 6x6 covariance, plus the
// feature tracks for bundle adjustment and the odometry-only trajectory.
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

namespace odometry {

// The stereo front end's options (stages/odometry/frontend.h). The fields
// without an initialiser are rows of the odometry table; the rest are fixed.
struct FrontEndOptions {
  std::string features;  // klt (FAST corners tracked by KLT) | orb | sift
  int max_features;      // per image
  int bucket_px;         // bucketing cell size
  int per_bucket;        // features kept per cell
  int fast_threshold;
  double min_disparity_px, max_disparity_px;
  double max_row_error_px = 1.0;  // |v_left - v_right| in the rectified pair
  double sigma_px = 0.5;          // 1-sigma of a matched feature position (the stage's sigma_px)
  int klt_window_px = 17;
  int klt_levels = 4;
  double max_fb_error_px = 0.5;    // forward-backward consistency of KLT
  double disparity_offset_px;      // added to every measured disparity (px)
  double highpass_sigma_px = 6.0;  // lighting removal before matching (Gaussian sigma, px; 0 = off)
  // klt: when tracking a pair fails (a fast turn without a prediction), the
  // pair is matched again with these rotation-invariant descriptors for a
  // coarse motion, then tracked again from it: sift | orb | none
  std::string rescue_features;
  // klt: a predicted rotation larger than this (rad) is taken out of the
  // current image before tracking into it.
  double derotate_above_rad = 0.07;
};

// The sliding-window bundle adjustment's options (stages/odometry/window.h).
// The fields without an initialiser are rows of the odometry table; the
// shared ones (sigma_px, loss, loss_scale, estimate_offset) are the stage's.
struct WindowOptions {
  int size;                     // pairs in the window (>= 2; 2: no refinement beyond the two-pair estimate)
  int max_points;               // points in the adjustment at most (the longest tracks first)
  int max_iterations = 5;       // warm-started: only the newest pose is new
  double sigma_px = 0.5;
  std::string loss = "huber";   // huber | cauchy | none
  double loss_scale = 2.0;      // in sigmas
  double outlier_chi2 = 7.81;   // an observation farther (chi-square 3 dof, 0.95) leaves the adjustment
  bool estimate_offset = true;  // the disparity offset as a parameter of the window
  double offset_sigma_px;       // prior on the offset about its previous estimate (px): a slow random walk
};

}  // namespace odometry

// Options: the table in stages/odometry/odometry.cc (`seamap odometry --help`,
// configs/default.yaml). A key that tunes one component is a field of that
// component's options; the keys several components share are the stage's.
struct OdometryOptions {
  odometry::FrontEndOptions frontend;
  odometry::WindowOptions window;
  double rescue_below_fraction;
  std::string objective, loss;
  double loss_scale;
  double sigma_px;
  bool estimate_disparity_offset;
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
