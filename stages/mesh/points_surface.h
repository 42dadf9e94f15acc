// The full-3-D surface (mesh.surface: points): Poisson surface
// reconstruction (PCL) of the dense stereo clouds, tile by tile, for
// overhangs and steep structure that a height field cannot hold; each tile
// trimmed to where points support it and decimated like the grid mesh.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "decimate.h"
#include "seamap/core/fs.h"

namespace seamap::mesh {

struct PointSurfaceSettings {
  double voxel_m = 0.01;   // the clouds thinned to one point per voxel (m)
  double tile_m = 5;       // reconstructed one tile (plus a margin) at a time (m)
  double trim_m = 0.02;    // a face with a corner farther than this from every point is dropped (m)
  int depth = 0;           // Poisson octree depth (0: nodes of about two voxels over the tile and margin)
  double tolerance_m = 0.01, max_normal_change_deg = 60;  // decimation, as the grid mesh's
  int threads = 1;         // tiles reconstructed in parallel
};

struct PointSurfaceStats {
  long points_read = 0, points_used = 0;  // read from the clouds; left after thinning
  // Reconstructed (tiles with margins); dropped by the trim; in the tiles
  // (the surface before decimation); kept (decimated).
  long poisson_faces = 0, trimmed_faces = 0, surface_faces = 0, faces = 0;
  int tiles = 0;
};

// Adds the surface to `out` (vertex colours requested; `sigma` a vertex
// property: the nearest point's sigma), vertices in the clouds' CRS less
// `offset`. `pair_centres[k]`: image pair k's left camera centre in the same
// frame, which orients the normals (a point faces the camera that saw it).
// Tiles meet along their edges without being stitched. Throws
// IoError/FormatError naming a cloud, InputError when no points remain.
PointSurfaceStats BuildPointSurface(const std::vector<fs::path>& clouds, const std::vector<fs::path>& cloud_infos,
                                    const Eigen::Vector3d& offset, const std::vector<Eigen::Vector3d>& pair_centres,
                                    const PointSurfaceSettings& settings, Mesh* out, OpenMesh::VPropHandleT<float> sigma);

}  // namespace seamap::mesh
