#include <iostream>

#include "seamap/core/command.h"
#include "seamap/core/fs.h"
#include "seamap/evaluate/evaluate.h"

namespace seamap {

void AddEvaluateCommand(CLI::App* app) {
  auto options = std::make_shared<EvaluateOptions>();
  auto output = std::make_shared<std::string>();
  CLI::App* sub = app->add_subcommand("evaluate", "Compare the products with ground truth; print metrics as JSON");
  sub->add_option("--gt", options->gt, "Ground-truth folder (the simulator's DIR/gt)");
  sub->add_option("--kitti-poses", options->kitti_poses, "KITTI ground-truth poses file (instead of --gt)");
  sub->add_option("--kitti-lengths", options->kitti_lengths_m, "KITTI sub-segment lengths (m)")->delimiter(',')
      ->capture_default_str();
  sub->add_option("--trajectory", options->trajectory,
                  "Trajectory product to score, in the products folder (default: trajectory.csv when optimize has run, "
                  "else trajectory_navigation.csv)");
  sub->add_option("--loop-min-overlap", options->loop_min_overlap,
                  "Loop closures: true footprint overlap that makes a pair overlapping")
      ->capture_default_str();
  sub->add_option("--products", options->products, "Products folder (OUT/products)");
  sub->add_option("--disparity", options->disparity,
                  "Score a disparity map (float TIFF, NaN invalid) instead of products (with --disparity-gt)");
  sub->add_option("--disparity-gt", options->disparity_gt, "Ground-truth disparity of the left image");
  sub->add_option("--disparity-gt-right", options->disparity_gt_right,
                  "Ground-truth disparity of the right image (to leave occluded pixels out)");
  sub->add_option("--disparity-gt-scale", options->disparity_gt_scale,
                  "Integer ground truth: disparity = value / scale (Middlebury 2003: 4)")
      ->capture_default_str();
  sub->add_option("--segment", options->segment_m, "Relative error per this distance travelled (m)")->capture_default_str();
  sub->add_option("--output", *output, "Also write the JSON to this file");
  sub->callback([options, output] {
    CheckOptionsOrThrow(*options);
    const std::string text = RunEvaluate(*options).dump(2);
    std::cout << text << std::endl;
    if (!output->empty()) WriteFileAtomic(*output, text + "\n");
  });
}

}  // namespace seamap
