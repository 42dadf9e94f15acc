#include "seamap/camera/disparity_scores.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"

namespace seamap {

DisparityScores ScoreDisparity(const cv::Mat& estimate, const cv::Mat& truth, const cv::Mat& truth_right) {
  if (estimate.size() != truth.size() || estimate.type() != CV_32F || truth.type() != CV_32F) {
    throw Error("disparity scores: the estimate and the ground truth must be float maps of one size");
  }
  DisparityScores s;
  int bad1 = 0, bad2 = 0;
  double abs_sum = 0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const float t = truth.at<float>(y, x);
      if (!(t > 0)) continue;
      if (!truth_right.empty()) {
        const int xr = static_cast<int>(std::lround(x - t));
        if (xr < 0 || xr >= truth.cols) continue;
        const float tr = truth_right.at<float>(y, xr);
        if (!(tr > 0) || std::abs(tr - t) > 1.0f) continue;  // occluded in the right view
      }
      ++s.known;
      const float e = estimate.at<float>(y, x);
      if (std::isnan(e)) continue;
      ++s.estimated;
      const double err = std::abs(e - t);
      abs_sum += err;
      bad1 += err > 1.0;
      bad2 += err > 2.0;
    }
  }
  if (s.known > 0) s.density = static_cast<double>(s.estimated) / s.known;
  if (s.estimated > 0) {
    s.bad1 = static_cast<double>(bad1) / s.estimated;
    s.bad2 = static_cast<double>(bad2) / s.estimated;
    s.mean_abs_error_px = abs_sum / s.estimated;
  }
  return s;
}

cv::Mat ReadDisparity(const std::string& path, double scale) {
  const cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw IoError(path, "cannot read the disparity image");
  if (raw.channels() != 1) throw FormatError(path, "expected a one-band disparity image");
  cv::Mat d;
  raw.convertTo(d, CV_32F, raw.depth() == CV_32F || raw.depth() == CV_64F ? 1.0 : 1.0 / scale);
  if (raw.depth() != CV_32F && raw.depth() != CV_64F) {
    d.setTo(std::nan(""), raw == 0);
  }
  return d;
}

}  // namespace seamap
