// A build tile's surface as a file (OUT/work/mesh/tiles/<bi>_<bj>.patch):
// what a workflow job per build tile hands the mesh's merge job. Binary,
// little-endian: "seamap patch 1\n", the counts, the vertices (x y z
// float64, id int64, shared_by uint8, r g b uint8, sigma float32), the faces
// (3 x int32), the points surface's figures for the tile.
#pragma once

#include "lod.h"
#include "points_surface.h"
#include "seamap/core/fs.h"

namespace seamap::mesh {

// Atomically; throws IoError.
void WritePatch(const SurfacePatch& patch, const PointSurfaceStats& stats, const fs::path& path);
// Throws IoError (missing: "its job did not finish"), FormatError (not a
// patch, cut short, a face's corner out of range) naming the file.
SurfacePatch ReadPatch(const fs::path& path, PointSurfaceStats* stats);

}  // namespace seamap::mesh
