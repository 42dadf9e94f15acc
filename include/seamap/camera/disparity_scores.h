// Disparity maps against their ground truth (Middlebury-style scores), and
// the disparity map files: for `seamap disparity` and `seamap evaluate`.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace seamap {

// Scores against a ground-truth disparity (0 or NaN = unknown): over the
// known pixels that are not occluded (the right view's ground truth, when
// given, agrees within 1 px at x - d), the fraction with an estimate
// (density) and, of those, the fractions off by more than 1 and 2 px.
struct DisparityScores {
  int known = 0, estimated = 0;
  double density = 0, bad1 = 0, bad2 = 0, mean_abs_error_px = 0;
};
DisparityScores ScoreDisparity(const cv::Mat& estimate, const cv::Mat& truth, const cv::Mat& truth_right = cv::Mat());

// Reads a disparity map: a float TIFF as written by `seamap disparity`, or
// an 8/16-bit ground truth divided by `scale` (Middlebury 2003: 4); 0 -> NaN.
cv::Mat ReadDisparity(const std::string& path, double scale = 1.0);

}  // namespace seamap
