// Image helpers shared by the stages: an atomic PNG write, bilinear
// sampling of 8-bit colour images, a raster's valid values.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "seamap/core/fs.h"

namespace seamap {

// Encodes `image` (8-bit, 1, 3 or 4 channels) as PNG and writes it
// atomically; throws IoError naming `path`.
void WritePngAtomic(const fs::path& path, const cv::Mat& image);

// The BGR colour of an 8-bit 3-channel image at (x, y), pixel centres at
// integers; beyond the border the edge pixels repeat.
cv::Vec3f BilinearBgr(const cv::Mat& image, double x, double y);

// The values of a single-band float raster (CV_32F) that are not NaN, in
// ascending order (for its percentiles).
std::vector<float> SortedValidValues(const cv::Mat& values);

}  // namespace seamap
