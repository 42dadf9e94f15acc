// The simulated seafloor: a depth heightfield on a fine grid in local NED
// (bilinear between nodes: the exact surface the renderer intersects and the
// ground-truth DEM samples) and a procedural colour albedo.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace seamap::sim {

struct TerrainSpec {
  double north_min_m = 0, north_max_m = 0, east_min_m = 0, east_max_m = 0;
  double cell_m = 0.01;
  double base_depth_m = 30.0;
  uint64_t seed = 1;
};

class Terrain {
 public:
  explicit Terrain(const TerrainSpec& spec);

  // Seafloor depth (m, positive down) at (north, east); NaN outside the grid.
  double Depth(double north_m, double east_m) const;
  // Depth and its gradient (d depth / d north, d depth / d east).
  double DepthAndGradient(double north_m, double east_m, Eigen::Vector2d* gradient) const;
  // Depth smoothed over ~1.5 m (what a terrain-following vehicle follows).
  double SmoothDepth(double north_m, double east_m) const;
  // Linear RGB albedo in [0, 1] at a seafloor point.
  Eigen::Vector3d Albedo(double north_m, double east_m) const;

  bool Contains(double north_m, double east_m) const;
  double MinDepth() const { return min_depth_; }
  double MaxDepth() const { return max_depth_; }
  // Upper bound of |gradient| (for safe ray marching).
  double MaxSlope() const { return max_slope_; }
  const TerrainSpec& spec() const { return spec_; }

 private:
  TerrainSpec spec_;
  cv::Mat depth_;   // CV_64F, row = north index, col = east index
  cv::Mat rock_;    // CV_32F in [0, 1]: rock cover (albedo)
  cv::Mat smooth_;  // CV_64F at coarse spacing
  double smooth_cell_m_ = 0.1;
  double min_depth_ = 0, max_depth_ = 0, max_slope_ = 0;
};

}  // namespace seamap::sim
