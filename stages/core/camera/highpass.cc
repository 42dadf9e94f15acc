#include "seamap/camera/highpass.h"

#include <opencv2/imgproc.hpp>

namespace seamap {

void HighPass(const cv::Mat& in, double sigma_px, cv::Mat* out) {
  if (sigma_px <= 0) {
    *out = in;
    return;
  }
  // The low-pass at a quarter of the resolution (the blur is wide), then back up.
  cv::Mat small, blur_small, blur;
  cv::resize(in, small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
  cv::GaussianBlur(small, blur_small, cv::Size(), sigma_px / 4, sigma_px / 4, cv::BORDER_REFLECT);
  cv::resize(blur_small, blur, in.size(), 0, 0, cv::INTER_LINEAR);
  cv::addWeighted(in, 1.0, blur, -1.0, 128.0, *out, CV_8U);
}

}  // namespace seamap
