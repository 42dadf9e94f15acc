// Dense stereo on a rectified pair: OpenCV's semi-global matching with a
// left-right consistency check, speckle filtering and NaN for invalid
// pixels; and the Middlebury-style scores of a disparity map.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "seamap/camera/disparity_scores.h"
#include "seamap/core/options.h"

namespace seamap {

// Options: the table in stages/dense/disparity.cc (`seamap disparity --help`; rows of the `dense` section).
struct DisparityOptions {
  int min_disparity, num_disparities, block_size;
  std::string mode;
  double p1, p2;
  int uniqueness;
  std::string lr_check;
  double lr_max_diff_px;
  int speckle_window;
  double speckle_range_px;
  int fill_gaps_px, subpixel_iterations, subpixel_window;
  std::string preset;

  DisparityOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Each disparity's confidence (CV_32F maps of the left image, NaN where the
// disparity is invalid or the measure was not made).
struct DisparityConfidence {
  // 1-sigma (px) of the subpixel fit: the window's residual noise over the
  // curvature of its SSD matching cost at the minimum (Gauss-Newton:
  // sigma^2 = s_r^2 / sum g^2). NaN without refinement.
  cv::Mat sigma_px;
  // Texture: RMS horizontal gradient of the right image over the window at
  // the match (grey levels / px); the SSD cost's curvature per window pixel
  // is twice its square. NaN without refinement.
  cv::Mat texture;
  // |left disparity - right view's disparity at the match| (px). NaN without
  // the left-right check.
  cv::Mat lr_difference_px;
};

// The disparity (x_left - x_right, px) of every left pixel of a rectified
// pair (8-bit grey or colour, the same size), CV_32F, NaN where invalid.
// `confidence` (optional) receives each disparity's confidence measures.
// Throws Error for pairs of different sizes or types.
cv::Mat ComputeDisparity(const cv::Mat& left, const cv::Mat& right, const DisparityOptions& options,
                         DisparityConfidence* confidence = nullptr);

}  // namespace seamap
