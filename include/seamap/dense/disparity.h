// Dense stereo on a rectified pair: OpenCV's semi-global matching with a
// left-right consistency check, speckle filtering and NaN for invalid
// pixels; and the Middlebury-style scores of a disparity map.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "seamap/camera/disparity_scores.h"

namespace seamap {

class OptionTable;

// Options of the dense matcher (the `dense` section).
struct DisparityOptions {
  int min_disparity = 0;       // px
  int num_disparities = 64;    // px, a multiple of 16 in [16, 1024]
  int block_size = 3;          // matching window (odd, 1..11)
  std::string mode = "3way";   // sgbm (5 paths) | hh (8 paths) | 3way
  double p1 = 8;               // smoothness penalties per channel and window pixel (P1 = p1 * cn * block^2)
  double p2 = 32;              // ... for larger jumps, > p1
  int uniqueness = 30;         // % margin of the best cost over the second, [0, 100]
  // Left-right consistency: "sgbm", SGBM's own check in its one pass (the
  // right view's disparities from the same costs, a whole-pixel tolerance:
  // lr_max_diff_px rounded up, at least 1); "full", a second SGBM pass on
  // the mirrored pair and a subpixel tolerance on top of it (twice the time;
  // Middlebury cones bad-2 1.69 -> 1.26 %, density 95.1 -> 92.7 %).
  std::string lr_check = "sgbm";
  double lr_max_diff_px = 1;   // disagreement allowed (px, > 0)
  int speckle_window = 400;    // connected regions smaller than this are removed (px; 0: off)
  double speckle_range_px = 1; // ... a region's disparity variation (px)
  // Gaps along a row up to this wide (after the checks) take the smaller of
  // the disparities at their two ends (the background's, as an occlusion's
  // would be; 0: off), px.
  int fill_gaps_px = 0;
  // Subpixel refinement: Lucas-Kanade iterations of each disparity along the
  // row (window `subpixel_window`, brightness offset removed; 0: SGBM's own
  // parabola fit only). A refined disparity that moves by more than 1 px
  // from SGBM's is dropped.
  int subpixel_iterations = 1;  // [0, 20] (more iterations add noise: each pixel follows its window's mean)
  int subpixel_window = 11;     // odd, 3..21 (px)
  // "opencv": OpenCV's StereoSGBM as its stereo_match sample sets it (block
  // 3, P1 8 cn 9, P2 32 cn 9, pre-filter cap 63, uniqueness 10, speckle 100 /
  // 32 px, disp12MaxDiff 1, 5 paths), the benchmarks' reference; "seamap": the options above.
  std::string preset = "seamap";

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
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
