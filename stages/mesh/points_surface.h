// The full-3-D surface (mesh.surface: points): Poisson surface
// reconstruction (PCL) of the dense stereo clouds, tile by tile, for
// overhangs and steep structure that a height field cannot hold; each tile
// trimmed to where points support it and decimated like the grid mesh.
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "decimate.h"
#include "lod.h"
#include "seamap/core/fs.h"

namespace seamap::mesh {

struct PointSurfaceSettings {
  double voxel_m = 0.01;   // the clouds thinned to one point per voxel (m)
  double trim_m = 0.02;    // a face with a corner farther than this from every point is dropped (m)
  int depth = 0;           // Poisson octree depth (0: nodes of about two voxels over the tile and margin)
  double tolerance_m = 0.01, max_normal_change_deg = 60;  // decimation, as the grid mesh's
  int threads = 1;         // threads per tile (normals; the Poisson solve is on one, to be deterministic)
};

struct PointSurfaceStats {
  long points_read = 0, points_used = 0;  // read from the clouds; reconstructed (thinned, tiles with their margins)
  // Reconstructed (tiles with margins); dropped by the trim; in the tiles
  // (the surface before decimation); kept (decimated).
  long poisson_faces = 0, trimmed_faces = 0, surface_faces = 0, faces = 0;
  int tiles = 0;
};

// The first pass: the clouds read one by one, each thinned and its points
// sorted into the build tiles' files in `dir` (each tile with a margin of a
// tenth of a tile and 4 voxels): memory holds one cloud. `grid`'s build
// tiles are squares of grid.tile_m * 2^grid.build_level (the outer ones
// reach out to hold every point); points in the clouds' CRS less `offset`,
// their pairs below `pairs`. Returns the points read. Throws
// IoError/FormatError naming a cloud, InputError when no points remain.
long SortPointsIntoTiles(const std::vector<fs::path>& clouds, const std::vector<fs::path>& cloud_infos,
                         const Eigen::Vector3d& offset, int pairs, const TileGrid& grid,
                         const PointSurfaceSettings& settings, const fs::path& dir);
// Build tile (bi, bj)'s file in `dir`.
fs::path PointBucket(const fs::path& dir, int bi, int bj);

// The surface, one build tile at a time, from the files SortPointsIntoTiles
// wrote in `bucket_dir` (removed as they are read with `remove_buckets`):
// memory holds one tile. `pair_centres[k]`: image pair k's left camera
// centre in the points' frame, which orients the normals (a point faces the
// camera that saw it).
class PointSurface {
 public:
  PointSurface(const std::vector<Eigen::Vector3d>& pair_centres, const TileGrid& grid,
               const PointSurfaceSettings& settings, const fs::path& bucket_dir, bool remove_buckets);
  // Build tile (bi, bj): Poisson of its points and margin, trimmed to the
  // points, cropped to the tile, decimated; colour and sigma the nearest
  // point's. Tiles meet along their edges without being stitched.
  // Thread-safe; each tile once.
  SurfacePatch Patch(int bi, int bj);
  PointSurfaceStats stats() const;  // (after the patches; points_read is the caller's)
  const fs::path& source() const { return scratch_; }  // (for messages)

 private:
  fs::path Bucket(int bi, int bj) const;
  std::vector<Eigen::Vector3d> centres_;
  TileGrid grid_;
  int bx_ = 1, by_ = 1;  // build tiles
  PointSurfaceSettings s_;
  fs::path scratch_;
  bool remove_buckets_ = true;
  mutable std::mutex mutex_;
  PointSurfaceStats stats_;
};

}  // namespace seamap::mesh
