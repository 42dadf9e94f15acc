// Point thinning to one point per voxel, shared by the dense stage (each
// pair's cloud) and the mesh's points surface (the clouds, then each tile).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace seamap {

// The members of `which` (indices into `xyz`) that PCL's UniformSampling
// keeps at one per voxel of edge `voxel_m` (the point nearest each voxel's
// centre), ascending. PCL 1.13 indexes voxels with an int: a set whose box
// holds more voxels than that is split along its longest side first.
std::vector<int> ThinToVoxels(const std::vector<Eigen::Vector3f>& xyz, const std::vector<int>& which, double voxel_m);

}  // namespace seamap
