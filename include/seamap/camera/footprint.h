// Camera footprints on a level seafloor and their overlap (for loop-closure
// hypotheses and for scoring them against ground truth).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

// A camera's footprint on a level seafloor: the image corners' rays from the
// left camera (pose world_from_camera, local NED, z down) to the plane
// z = floor_z, as a polygon in (north, east); empty when a ray misses it.
std::vector<Eigen::Vector2d> Footprint(const Rigid3& world_from_camera, const Eigen::Matrix3d& k, int width, int height,
                                       double floor_z);

// Overlap of two footprints: the intersection's area over the smaller one's
// (0 when either is empty).
double FootprintOverlap(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b);

}  // namespace seamap
