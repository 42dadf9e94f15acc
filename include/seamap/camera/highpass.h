// Removes an image's low frequencies (lighting falloff, vignetting, haze),
// which move with the camera rather than with the scene and would hold KLT
// at zero motion.
#pragma once

#include <opencv2/core.hpp>

namespace seamap {

// image - Gaussian blur of sigma_px + 128, saturated to 8 bits (sigma_px <= 0: a copy).
void HighPass(const cv::Mat& in, double sigma_px, cv::Mat* out);

}  // namespace seamap
