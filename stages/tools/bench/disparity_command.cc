#include <algorithm>
#include <iostream>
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

void AddDisparityCommand(CLI::App* app) {
  struct Args {
    DisparityOptions options;
    std::string left, right, output, confidence, gt, gt_right;
    double gt_scale = 1.0;
    int repeat = 1;
    int threads = 0;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "disparity", "Dense disparity of one rectified pair (float TIFF, NaN = invalid), optionally scored against a ground truth");
  sub->add_option("left", a->left, "Left (reference) rectified image")->required();
  sub->add_option("right", a->right, "Right rectified image")->required();
  sub->add_option("--output", a->output, "Disparity TIFF to write (float32 px, x_left - x_right; NaN = invalid)")->required();
  sub->add_option("--confidence", a->confidence,
                  "Confidence TIFF to write (float32 bands: sigma px, texture grey/px, left-right difference px)");
  sub->add_option("--gt", a->gt, "Ground-truth disparity of the left image (prints the scores as JSON)");
  sub->add_option("--gt-right", a->gt_right, "Ground-truth disparity of the right image (to leave occluded pixels out)");
  sub->add_option("--gt-scale", a->gt_scale, "Integer ground truth: disparity = value / scale (Middlebury 2003: 4)")
      ->capture_default_str();
  sub->add_option("--repeat", a->repeat,
                  "Match the pair this many times and report the median time (the first call pays OpenCV's set-up)")
      ->capture_default_str();
  sub->add_option("--threads", a->threads, "Worker threads of the matcher (0: all cores)")->capture_default_str();
  a->flags = std::make_unique<TableFlags>(sub, DisparityOptions::Table().Bind(&a->options));
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    if (!(a->gt_scale > 0)) throw OptionError("--gt-scale: expected > 0");
    if (a->repeat < 1) throw OptionError("--repeat: expected >= 1");
    if (a->threads < 0) throw OptionError("--threads: expected >= 0");
    if (a->threads > 0) cv::setNumThreads(a->threads);
    const cv::Mat left = cv::imread(a->left, cv::IMREAD_COLOR), right = cv::imread(a->right, cv::IMREAD_COLOR);
    if (left.empty()) throw IoError(a->left, "cannot read the image");
    if (right.empty()) throw IoError(a->right, "cannot read the image");
    cv::Mat d;
    DisparityConfidence confidence;
    std::vector<double> times;
    for (int i = 0; i < a->repeat; ++i) {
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
      const cv::Mat truth = ReadDisparity(a->gt, a->gt_scale);
      const cv::Mat truth_right = a->gt_right.empty() ? cv::Mat() : ReadDisparity(a->gt_right, a->gt_scale);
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
