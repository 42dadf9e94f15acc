// `seamap odometry --out OUT` (after `seamap ingest`): stereo visual odometry
// between consecutive pairs, each edge with its 6x6 covariance, plus the
// feature tracks for bundle adjustment and the odometry-only trajectory.
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

struct OdometryOptions {
  std::string features = "klt";      // klt | orb | sift
  // klt: a pair whose tracking fails, or has fewer inliers than
  // rescue_below_fraction of the features there were to track, is matched
  // again with these rotation-invariant descriptors: sift | orb | none.
  std::string rescue_features = "orb";
  double rescue_below_fraction = 0.25;
  std::string objective = "reprojection";  // reprojection (two-pair stereo BA) | ml3d (ML 3D registration)
  std::string loss = "huber";        // huber | cauchy | none
  double loss_scale = 2.0;           // robust loss scale, in sigmas (> 0)
  int max_features = 1200;           // per image (>= 20)
  int bucket_px = 48;                // bucketing cell (px, >= 8)
  int per_bucket = 4;                // features per cell (>= 1)
  int fast_threshold = 15;           // FAST corner threshold (grey levels, 1..255)
  double min_disparity_px = 0.5;     // (px, > 0)
  double max_disparity_px = 256;     // (px, > min)
  double sigma_px = 0.5;             // 1-sigma of a feature position (px, > 0)
  double disparity_offset_px = 0.0;  // added to every measured disparity (px; a known rectification bias)
  // Reprojection objective: estimate the pair's disparity offset with each
  // motion and apply the running estimate to later triangulations.
  bool estimate_disparity_offset = true;
  // Sliding-window bundle adjustment over the last window_size pairs (2: the
  // two-pair estimates only), with at most window_max_points points; the
  // disparity offset's prior per window is window_offset_sigma_px about the
  // previous window's estimate (a slow random walk).
  int window_size = 6;
  int window_max_points = 1000;
  double window_offset_sigma_px = 0.05;
  int ransac_iterations = 200;       // (>= 10)
  double inlier_chi2 = 7.81;         // Mahalanobis inlier gate, chi-square 3 dof (> 0)
  int min_inliers = 15;              // fewer: the edge fails (>= 3)
  // The navigation prior's motion (when the mission has one) predicts each
  // pair's motion for tracking, gates the edges and covers failed ones;
  // false: vision alone (constant velocity predicts, failed steps repeat the
  // previous one).
  bool use_navigation = true;
  // Consistency with the navigation prior's motion: 1-sigma of the prior's
  // relative translation (m + fraction of the step) and rotation (rad), and the
  // chi-square (6 dof) above which the edge is flagged inconsistent.
  double nav_sigma_m = 0.05;
  double nav_sigma_fraction = 0.05;
  double nav_sigma_rad = 0.01;
  double nav_gate_chi2 = 22.46;

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);  // section "odometry"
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

namespace CLI {
class App;
}
namespace seamap {
void AddOdometryCommand(CLI::App* app);
}  // namespace seamap
