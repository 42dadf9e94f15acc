#include "seamap/core/image.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"

namespace seamap {

void WritePngAtomic(const fs::path& path, const cv::Mat& image) {
  std::vector<uchar> png;
  if (image.empty() || !cv::imencode(".png", image, png)) throw IoError(path.string(), "cannot encode the PNG");
  AtomicFile file(path);
  file.stream().write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  file.Commit();
}

cv::Vec3f BilinearBgr(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double tx = x - x0, ty = y - y0;
  cv::Vec3f out(0, 0, 0);
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      const int xx = std::clamp(x0 + dx, 0, image.cols - 1), yy = std::clamp(y0 + dy, 0, image.rows - 1);
      const double w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty);
      const cv::Vec3b& p = image.at<cv::Vec3b>(yy, xx);
      for (int c = 0; c < 3; ++c) out[c] += static_cast<float>(w * p[c]);
    }
  }
  return out;
}

std::vector<float> SortedValidValues(const cv::Mat& values) {
  std::vector<float> v;
  for (int r = 0; r < values.rows; ++r) {
    for (int c = 0; c < values.cols; ++c) {
      if (!std::isnan(values.at<float>(r, c))) v.push_back(values.at<float>(r, c));
    }
  }
  std::sort(v.begin(), v.end());
  return v;
}

}  // namespace seamap
