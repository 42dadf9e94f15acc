// The mesh's texture: each face coloured from its best view, seen without
// occlusion; the views chosen smoothly over the mesh, so that faces of one
// view form charts; the charts cut from their images and packed into one
// atlas; the seams between charts levelled (a colour gain per chart, fitted to
// the colours both sides show at the seam vertices, then per-vertex
// corrections that blend the rest away); optionally the underwater colour
// correction of the orthomosaic.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/camera/camera.h"
#include "seamap/formats/camera_views.h"

namespace seamap::mesh {

struct TextureSettings {
  double texel_scale = 1;        // texels per image pixel at most ((0, 1])
  int atlas_max_px = 4096;       // longest atlas side; texels are scaled down until the charts fit
  double smoothness = 1;         // label smoothing: cost of a neighbour in another view, in -log(score ratio)
  int visibility_downsample = 4; // depth buffer pixels per image pixel along each axis
  double depth_tolerance_m = 0.01;  // a face is hidden when something is this much nearer (plus the depth buffer's slack)
  bool level_seams = true;
  Eigen::Vector3d attenuation_bgr_per_m = Eigen::Vector3d::Zero();  // colour *= exp(beta * (range - median))
  double attenuation_median_range_m = 0;
  int threads = 1;
  bool show_progress = true;
};

struct TextureResult {
  cv::Mat atlas;                                   // 8-bit BGR
  // Per face corner, OBJ's convention (u right, v up, in [0, 1]). A face no
  // view sees has all three corners on one grey texel (zero UV area).
  std::vector<std::array<Eigen::Vector2f, 3>> uv;
  std::vector<int> face_view;                      // the view per face, -1: none
  long textured_faces = 0;
  int charts = 0;
  double texel_scale = 0;                          // texels per image pixel, as used
  // Median |colour difference| (mean of B, G, R) across chart seams at edge
  // midpoints, before and after levelling.
  double seam_step_raw = 0, seam_step_levelled = 0;
  // Per vertex: its colour (BGR) before and after levelling, the views'
  // about it (mean over its charts); negative where no chart holds it.
  std::vector<cv::Vec3f> vertex_raw, vertex_levelled;
};

// `vertices` in the views' world frame (NED), `faces` counter-clockwise seen
// from their front (as in any right-handed frame: x east, y north, z up).
// `anchors` (optional, per vertex; negative: none): colours the levelling
// matches (a neighbouring tile's levelled colours at the vertices the tiles
// share). Throws IoError naming an image that cannot be read.
TextureResult TextureFaces(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                           const PinholeCamera& camera, const std::vector<CameraView>& views,
                           const TextureSettings& settings, const std::vector<cv::Vec3f>* anchors = nullptr);

// Calls fn(x, y, b0, b1, b2) for each pixel of a width x height raster whose
// centre (x + 0.5, y + 0.5 in the coordinates of a, b, c) lies in the triangle,
// with its barycentric coordinates; with `grow_px` > 0, also for the pixels
// whose centre is within grow_px outside it (their coordinates clamped to
// the triangle).
template <class Fn>
void RasterTriangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, int width, int height,
                    Fn&& fn, double grow_px = 0) {
  const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
  if (!(std::abs(area) > 1e-12)) return;
  // Each coordinate's value at grow_px outside its opposite edge.
  const double g0 = -grow_px * (c - b).norm() / std::abs(area), g1 = -grow_px * (a - c).norm() / std::abs(area),
               g2 = -grow_px * (b - a).norm() / std::abs(area);
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}) - 0.5 - grow_px)));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}) - 0.5 + grow_px)));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}) - 0.5 - grow_px)));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}) - 0.5 + grow_px)));
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      double w0 = ((b.x() - px) * (c.y() - py) - (c.x() - px) * (b.y() - py)) / area;
      double w1 = ((c.x() - px) * (a.y() - py) - (a.x() - px) * (c.y() - py)) / area;
      double w2 = 1 - w0 - w1;
      if (w0 < g0 || w1 < g1 || w2 < g2) continue;
      if (w0 < 0 || w1 < 0 || w2 < 0) {
        w0 = std::max(w0, 0.0), w1 = std::max(w1, 0.0), w2 = std::max(w2, 0.0);
        const double sum = w0 + w1 + w2;
        w0 /= sum, w1 /= sum, w2 /= sum;
      }
      fn(x, y, w0, w1, w2);
    }
  }
}

// An oblique view of a textured mesh (orthographic, from the south-south-
// west, 50 degrees above the horizon, lit from the north-west), drawn part by
// part (each part with its own texture) into one z-buffer; vertices in x
// east, y north, z up. Relief is exaggerated (1..5x, so that it shows);
// levels are stretched for dark seafloor images; pixels the mesh does not
// cover are white.
class PreviewRenderer {
 public:
  // For a mesh within the box [lo, hi].
  PreviewRenderer(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int width_px);
  void Draw(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
            const TextureResult& texture);
  cv::Mat Image() const;
  double exaggeration() const { return exaggeration_; }

 private:
  Eigen::Vector3d ScreenPoint(const Eigen::Vector3d& v) const;  // (x px, y px, depth)
  Eigen::Vector3d centre_, to_eye_, right_, up_, forward_, light_;
  Eigen::Vector2d screen_lo_;
  double exaggeration_ = 1, scale_ = 1, margin_px_ = 0;
  cv::Mat depth_, lit_;
};

}  // namespace seamap::mesh
