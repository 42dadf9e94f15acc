// `seamap evaluate`: metrics of the products against ground truth, as JSON.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamap/core/options.h"

namespace seamap {

// Options: the table in stages/tools/evaluate/evaluate.cc (`seamap evaluate --help`)
// holds the tunables; the paths and the KITTI lengths are command-line
// arguments only (no rows).
struct EvaluateOptions {
  std::string gt;        // ground-truth folder (simulator DIR/gt); or give kitti_poses
  std::string products;  // OUT/products
  // Which trajectory product to score (e.g. trajectory_odometry.csv); empty:
  // trajectory.csv (seamap optimize's) when it exists, else trajectory_navigation.csv.
  std::string trajectory;
  // A KITTI ground-truth poses file (12 numbers per line: cam0 in the first
  // cam0 frame) for a camera-only KITTI survey, scored by the KITTI devkit
  // protocol over sub-segments of `kitti_lengths_m` (m, each > 0).
  std::string kitti_poses;
  std::vector<double> kitti_lengths_m = {10, 20, 30, 40};
  // A disparity map (float TIFF, NaN invalid) scored against a ground truth
  // (Middlebury-style: disparity_gt_scale divides integer maps, 0 unknown;
  // the right view's truth leaves occluded pixels out), instead of products.
  std::string disparity, disparity_gt, disparity_gt_right;
  double segment_m, loop_min_overlap, disparity_gt_scale;

  EvaluateOptions();
  // The table's rows, and the arguments each mode needs (--gt or --kitti-poses
  // and --products; or --disparity with --disparity-gt).
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Trajectory metrics (camera positions; world = local NED):
// {"trajectory": {"pairs", "ate": {"rms_m", "max_m"}, "ate_aligned": {...},
//  "rpe": {"segment_m", "count", "translation_rms_m", "translation_pct", "rotation_deg_per_m"},
//  "horizontal_consistency": {"count", "mean_nees_per_dof", "fraction_within_2sigma"}},
//  "kitti": {"lengths_m", "segments", "translation_pct", "rotation_deg_per_m"},
//  "odometry_edges": {"count", "ok", "mean_nees_per_dof", "translation_rms_m", "rotation_rms_deg"}}
// (odometry_edges when OUT/work/odometry/edges.csv exists), and
// "dem" (stages/evaluate/dem_metrics.h) when OUT/products/dem.tif and the
// true DEM exist.
// With `disparity`: {"disparity": {"known", "estimated", "density", "bad1",
// "bad2", "mean_abs_error_px"}} only.
nlohmann::json RunEvaluate(const EvaluateOptions& options);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap evaluate` on the main command line.
void AddEvaluateCommand(CLI::App* app);
}  // namespace seamap
