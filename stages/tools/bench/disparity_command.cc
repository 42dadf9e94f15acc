#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/command.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/options.h"
#include "seamap/core/timer.h"
#include "seamap/dense/disparity.h"
#include "seamap/geo/raster.h"
#include "seamap/tools/bench.h"

namespace seamap {
namespace {

// The benchmark's own tunables (the matcher's are DisparityOptions').
struct DisparityBenchOptions {
  double gt_scale;
  int repeat, threads;

  DisparityBenchOptions() { Table().SetDefaults(this); }
  bool Check(std::string* why) const { return Table().Check(*this, why); }
  static const OptionTable& Table();
};

const OptionTable& DisparityBenchOptions::Table() {
  static const OptionTable table = OptionTable("disparity", "the disparity benchmark: scoring and timing", {
      {"gt_scale", &DisparityBenchOptions::gt_scale, "", Range::Above(0), 1.0,
       "integer ground truth: disparity = value / scale (Middlebury 2003: 4)"},
      {"repeat", &DisparityBenchOptions::repeat, "", Range::AtLeast(1), 1,
       "match the pair this many times and report the median time (the first call pays OpenCV's set-up)"},
      {"threads", &DisparityBenchOptions::threads, "", Range::AtLeast(0), 0,
       "worker threads of the matcher (0: all cores)"},
  });
  return table;
}

}  // namespace

void AddDisparityCommand(CLI::App* app) {
  struct Args {
    DisparityOptions options;
    DisparityBenchOptions bench;
    std::string left, right, output, confidence, gt, gt_right;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "disparity", "Dense disparity of one rectified pair (float TIFF, NaN = invalid), optionally scored against a ground truth");
  // The images and the files to write or score against are paths, not tunables with a default: plain options.
  sub->add_option("left", a->left, "Left (reference) rectified image")->required();
  sub->add_option("right", a->right, "Right rectified image")->required();
  sub->add_option("--output", a->output, "Disparity TIFF to write (float32 px, x_left - x_right; NaN = invalid)")->required();
  sub->add_option("--confidence", a->confidence,
                  "Confidence TIFF to write (float32 bands: sigma px, texture grey/px, left-right difference px)");
  sub->add_option("--gt", a->gt, "Ground-truth disparity of the left image (prints the scores as JSON)");
  sub->add_option("--gt-right", a->gt_right, "Ground-truth disparity of the right image (to leave occluded pixels out)");
  // The matcher's and the benchmark's tunables: a flag per row of their tables, and --config.
  OnTableCommand(sub, &a->options, &a->bench, [a] {
    if (a->bench.threads > 0) cv::setNumThreads(a->bench.threads);
    const cv::Mat left = cv::imread(a->left, cv::IMREAD_COLOR), right = cv::imread(a->right, cv::IMREAD_COLOR);
    if (left.empty()) throw IoError(a->left, "cannot read the image");
    if (right.empty()) throw IoError(a->right, "cannot read the image");
    cv::Mat d;
    DisparityConfidence confidence;
    std::vector<double> times;
    for (int i = 0; i < a->bench.repeat; ++i) {
      const Timer timer;
      d = ComputeDisparity(left, right, a->options, &confidence);
      times.push_back(timer.ElapsedSeconds());
    }
    std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
    const double seconds = times[times.size() / 2];
    std::vector<uchar> bytes;
    if (!cv::imencode(".tiff", d, bytes)) throw IoError(a->output, "cannot encode the disparity as TIFF");
    AtomicFile out{fs::path(a->output)};
    out.stream().write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!a->confidence.empty()) {
      GeoRaster bands;  // image coordinates: epsg 0
      bands.bands = {confidence.sigma_px, confidence.texture, confidence.lr_difference_px};
      bands.band_names = {"sigma_px", "texture_grey_per_px", "lr_difference_px"};
      WriteGeoTiff(bands, a->confidence);
    }
    out.Commit();
    spdlog::info("{}x{} disparities in {:.3f} s ({} preset): {}", d.cols, d.rows, seconds, a->options.preset, a->output);
    if (!a->gt.empty()) {
      const cv::Mat truth = ReadDisparity(a->gt, a->bench.gt_scale);
      const cv::Mat truth_right = a->gt_right.empty() ? cv::Mat() : ReadDisparity(a->gt_right, a->bench.gt_scale);
      if (truth.size() != d.size()) throw FormatError(a->gt, "the ground truth's size differs from the images'");
      const DisparityScores s = ScoreDisparity(d, truth, truth_right);
      const nlohmann::json j = {{"preset", a->options.preset}, {"known", s.known},      {"estimated", s.estimated},
                                {"density", s.density},        {"bad1", s.bad1},        {"bad2", s.bad2},
                                {"mean_abs_error_px", s.mean_abs_error_px}, {"seconds", seconds}};
      std::cout << j.dump(2) << std::endl;
    }
  });
}

}  // namespace seamap
