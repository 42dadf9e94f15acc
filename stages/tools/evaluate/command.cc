#include <iostream>
#include <memory>
#include <string>

#include "seamap/core/command.h"
#include "seamap/core/fs.h"
#include "seamap/evaluate/evaluate.h"

namespace seamap {

void AddEvaluateCommand(CLI::App* app) {
  struct Args {
    EvaluateOptions options;
    std::string output;
  };
  auto a = std::make_shared<Args>();
  EvaluateOptions& o = a->options;
  CLI::App* sub = app->add_subcommand("evaluate", "Compare the products with ground truth; print metrics as JSON");
  // The paths are arguments, not tunables with a default: plain options (EvaluateOptions::Check says which are needed).
  sub->add_option("--gt", o.gt, "Ground-truth folder (the simulator's DIR/gt)");
  sub->add_option("--kitti-poses", o.kitti_poses, "KITTI ground-truth poses file (instead of --gt)");
  // A list with a ',' delimiter, which a table row cannot hold: a plain option.
  sub->add_option("--kitti-lengths", o.kitti_lengths_m, "KITTI sub-segment lengths (m)")->delimiter(',')
      ->capture_default_str();
  sub->add_option("--trajectory", o.trajectory,
                  "Trajectory product to score, in the products folder (default: trajectory.csv when optimize has run, "
                  "else trajectory_navigation.csv)");
  sub->add_option("--products", o.products, "Products folder (OUT/products)");
  sub->add_option("--disparity", o.disparity,
                  "Score a disparity map (float TIFF, NaN invalid) instead of products (with --disparity-gt)");
  sub->add_option("--disparity-gt", o.disparity_gt, "Ground-truth disparity of the left image");
  sub->add_option("--disparity-gt-right", o.disparity_gt_right,
                  "Ground-truth disparity of the right image (to leave occluded pixels out)");
  sub->add_option("--output", a->output, "Also write the JSON to this file");
  // The tunables: a flag per row of EvaluateOptions::Table(), and --config.
  OnTableCommand(sub, &a->options, [a] {
    const std::string text = RunEvaluate(a->options).dump(2);
    std::cout << text << std::endl;
    if (!a->output.empty()) WriteFileAtomic(a->output, text + "\n");
  });
}

}  // namespace seamap
