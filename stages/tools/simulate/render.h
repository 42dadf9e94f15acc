// Ray-casting renderer of the simulated seafloor: each pixel's ray (through the
// distortion model) is intersected exactly with the bilinear heightfield and
// shaded by a strobe with underwater attenuation, vignetting and sensor noise.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/camera/camera.h"
#include "seamap/geometry/rigid3.h"
#include "terrain.h"

namespace seamap::sim {

struct RenderSettings {
  Eigen::Vector3d attenuation_per_m{0.15, 0.05, 0.06};  // R, G, B (coastal water)
  double gain = 5.0;                                     // strobe power (linear units at 1 m)
  double read_noise_dn = 1.5;                            // 8-bit digital numbers
  double shot_noise = 0.03;                              // variance per DN
};

// First intersection (ray parameter > 0) of origin + s * direction with the
// terrain: the returned point is at most 1e-5 m above the surface (vertically).
// False if the ray leaves the terrain grid or has not converged in 2000 steps
// (grazing rays; such pixels render black).
bool IntersectTerrain(const Terrain& terrain, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      Eigen::Vector3d* hit);

class Renderer {
 public:
  Renderer(const Terrain& terrain, const PinholeCamera& camera, const RenderSettings& settings);
  // 8-bit BGR image seen from `world_from_camera` with the strobe at
  // `light_in_world`; `noise_seed` makes the sensor noise repeatable.
  cv::Mat Render(const Rigid3& world_from_camera, const Eigen::Vector3d& light_in_world, uint64_t noise_seed) const;

 private:
  const Terrain& terrain_;
  PinholeCamera camera_;
  RenderSettings settings_;
  std::vector<Eigen::Vector3d> rays_;  // unit rays in the camera frame, row-major pixels
};

}  // namespace seamap::sim
