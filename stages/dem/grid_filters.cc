#include "grid_filters.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "seamap/core/image.h"

namespace seamap::dem {
namespace {

// The median of cell (r, c)'s valid neighbours within `h` cells (the cell
// itself among them); `window` is scratch.
float NeighbourhoodMedian(const cv::Mat& z, int r, int c, int h, std::vector<float>* window) {
  window->clear();
  for (int dr = -h; dr <= h; ++dr) {
    for (int dc = -h; dc <= h; ++dc) {
      const float w = z.at<float>(r + dr, c + dc);
      if (!std::isnan(w)) window->push_back(w);
    }
  }
  std::nth_element(window->begin(), window->begin() + window->size() / 2, window->end());
  return (*window)[window->size() / 2];
}

// Median filter of isolated spikes (|z - median| > 3 sigma) over `inner`
// grown by the hole filling's reach; the changes inside `counted` are counted.
void MedianFilter(const GridSpec& spec, std::vector<cv::Mat>* bands, const cv::Rect& inner, const cv::Rect& counted,
                  long* median_count) {
  cv::Mat& z = (*bands)[kElevation];
  const cv::Mat& s = (*bands)[kSigma];
  const int fill = spec.options.fill_holes_cells;
  const int h = spec.options.median_filter_cells / 2;
  const cv::Rect region = cv::Rect(inner.x - fill, inner.y - fill, inner.width + 2 * fill, inner.height + 2 * fill) &
                          cv::Rect(h, h, z.cols - 2 * h, z.rows - 2 * h);
  cv::Mat out = z.clone();
  std::vector<float> window;
  for (int r = region.y; r < region.y + region.height; ++r) {
    for (int c = region.x; c < region.x + region.width; ++c) {
      const float v = z.at<float>(r, c);
      if (std::isnan(v)) continue;
      const float m = NeighbourhoodMedian(z, r, c, h, &window);
      if (std::abs(v - m) > 3 * s.at<float>(r, c)) {
        out.at<float>(r, c) = m;
        if (counted.contains({c, r})) ++*median_count;
      }
    }
  }
  z = out;
}

// Fills the hole at cell (r, c) of `bands` into `out`, from the nearest
// valid cell in each axis direction within `fill` cells, along the axes
// whose gap is no wider than `fill`: elevation their inverse-distance mean,
// sigma their largest plus half their spread, count 0, source the nearest's.
// False (nothing written) when no axis spans the gap.
bool FillCell(const std::vector<cv::Mat>& bands, int r, int c, int fill, std::vector<cv::Mat>* out) {
  const cv::Mat& z = bands[kElevation];
  const cv::Mat& s = bands[kSigma];
  // The nearest valid cell in each axis direction within reach.
  const int dirs[4][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}};
  int dist[4] = {0, 0, 0, 0};
  for (int k = 0; k < 4; ++k) {
    for (int d = 1; d <= fill; ++d) {
      const int rr = r + dirs[k][0] * d, cc = c + dirs[k][1] * d;
      if (rr < 0 || cc < 0 || rr >= z.rows || cc >= z.cols) break;
      if (!std::isnan(z.at<float>(rr, cc))) {
        dist[k] = d;
        break;
      }
    }
  }
  double sw = 0, swz = 0, smax = 0, zmin = 1e30, zmax = -1e30;
  int nearest = -1;
  for (int axis = 0; axis < 2; ++axis) {
    const int a = 2 * axis, b = 2 * axis + 1;
    if (!dist[a] || !dist[b] || dist[a] + dist[b] - 1 > fill) continue;  // the gap is wider than `fill`
    for (int k : {a, b}) {
      const int rr = r + dirs[k][0] * dist[k], cc = c + dirs[k][1] * dist[k];
      const double v = z.at<float>(rr, cc), w = 1.0 / dist[k];
      sw += w;
      swz += w * v;
      smax = std::max(smax, double(s.at<float>(rr, cc)));
      zmin = std::min(zmin, v);
      zmax = std::max(zmax, v);
      if (nearest < 0 || dist[k] < dist[nearest]) nearest = k;
    }
  }
  if (sw == 0) return false;
  (*out)[kElevation].at<float>(r, c) = static_cast<float>(swz / sw);
  (*out)[kSigma].at<float>(r, c) = static_cast<float>(smax + 0.5 * (zmax - zmin));
  (*out)[kCount].at<float>(r, c) = 0;
  (*out)[kSource].at<float>(r, c) =
      bands[kSource].at<float>(r + dirs[nearest][0] * dist[nearest], c + dirs[nearest][1] * dist[nearest]);
  return true;
}

// Hole filling (FillCell) of the cells of `inner` with no elevation; the
// cells filled inside `counted` are counted.
void FillHoles(const GridSpec& spec, std::vector<cv::Mat>* bands, const cv::Rect& inner, const cv::Rect& counted,
               long* filled_count) {
  const cv::Mat& z = (*bands)[kElevation];
  std::vector<cv::Mat> out = {z.clone(), (*bands)[kSigma].clone(), (*bands)[kCount].clone(),
                              (*bands)[kSource].clone()};
  for (int r = inner.y; r < inner.y + inner.height; ++r) {
    for (int c = inner.x; c < inner.x + inner.width; ++c) {
      if (!std::isnan(z.at<float>(r, c))) continue;
      if (FillCell(*bands, r, c, spec.options.fill_holes_cells, &out) && counted.contains({c, r})) ++*filled_count;
    }
  }
  *bands = out;
}

}  // namespace

void PostProcess(const GridSpec& spec, std::vector<cv::Mat>* bands, const cv::Rect& inner, const cv::Rect& counted,
                 long* median_count, long* filled_count) {
  if (spec.options.median_filter_cells > 0) MedianFilter(spec, bands, inner, counted, median_count);
  if (spec.options.fill_holes_cells > 0) FillHoles(spec, bands, inner, counted, filled_count);
}

namespace {

// Calls f(dr, dc, v) for each valid cell v of the window of half-width h about
// (r, col), row by row.
template <typename F>
void ForEachInWindow(const cv::Mat& z, int r, int col, int h, F f) {
  for (int dr = -h; dr <= h; ++dr) {
    for (int dc = -h; dc <= h; ++dc) {
      const int rr = r + dr, cc = col + dc;
      if (rr < 0 || cc < 0 || rr >= z.rows || cc >= z.cols) continue;
      const float v = z.at<float>(rr, cc);
      if (std::isnan(v)) continue;
      f(dr, dc, v);
    }
  }
}

}  // namespace

cv::Mat Traversability(const GridSpec& spec, const cv::Mat& z, const cv::Rect& inner) {
  cv::Mat out(inner.size(), CV_32F, cv::Scalar(0));
  const int h = spec.options.window_cells / 2;
  const int need = std::max(3, spec.options.window_cells * spec.options.window_cells / 2);
  const double tan_max = std::tan(spec.options.max_slope_deg * M_PI / 180), c = spec.cell_size_m;
  for (int r = inner.y; r < inner.y + inner.height; ++r) {
    for (int col = inner.x; col < inner.x + inner.width; ++col) {
      if (std::isnan(z.at<float>(r, col))) continue;
      Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int n = 0;
      ForEachInWindow(z, r, col, h, [&](int dr, int dc, float v) {
        const Eigen::Vector3d q(1.0, dc * c, -dr * c);
        a += q * q.transpose();
        b += q * (v - z.at<float>(r, col));
        ++n;
      });
      if (n < need) continue;
      const Eigen::Vector3d plane = a.ldlt().solve(b);
      double rss = 0;
      ForEachInWindow(z, r, col, h, [&](int dr, int dc, float v) {
        const double e = v - z.at<float>(r, col) - plane.dot(Eigen::Vector3d(1.0, dc * c, -dr * c));
        rss += e * e;
      });
      const bool steep = plane.tail<2>().norm() > tan_max, rough = std::sqrt(rss / n) > spec.options.max_roughness_m;
      out.at<float>(r - inner.y, col - inner.x) = steep || rough ? 2.f : 1.f;
    }
  }
  return out;
}

void WritePreview(const cv::Mat& elevation, const cv::Mat& shade, const fs::path& path) {
  const std::vector<float> values = SortedValidValues(elevation);
  cv::Mat out(elevation.size(), CV_8UC4, cv::Scalar(255, 255, 255, 0));
  if (!values.empty()) {
    const float lo = values[values.size() / 50], hi = std::max(lo + 1e-6f, values[values.size() * 49 / 50]);
    cv::Mat grey(elevation.size(), CV_8U, cv::Scalar(0));
    for (int r = 0; r < elevation.rows; ++r) {
      for (int c = 0; c < elevation.cols; ++c) {
        const float v = elevation.at<float>(r, c);
        if (!std::isnan(v)) grey.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * (v - lo) / (hi - lo));
      }
    }
    cv::Mat colour;
    cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
    for (int r = 0; r < elevation.rows; ++r) {
      for (int c = 0; c < elevation.cols; ++c) {
        if (std::isnan(elevation.at<float>(r, c))) continue;
        const float sh = shade.at<float>(r, c);
        const double k = 0.35 + 0.65 * (std::isnan(sh) ? 0.7 : sh / 255.0);
        const cv::Vec3b bgr = colour.at<cv::Vec3b>(r, c);
        out.at<cv::Vec4b>(r, c) = cv::Vec4b(cv::saturate_cast<uint8_t>(bgr[0] * k),
                                            cv::saturate_cast<uint8_t>(bgr[1] * k),
                                            cv::saturate_cast<uint8_t>(bgr[2] * k), 255);
      }
    }
  }
  WritePngAtomic(path, out);
}

}  // namespace seamap::dem
