// `seamap mesh`: the terrain mesh. The fused DEM triangulated on its grid
// (a vertex per cell centre, two triangles per square of four), tile by
// tile, each tile decimated by OpenMesh (quadric priority, a Hausdorff bound
// on the distance to the full-resolution vertices, no normal flips) with its
// tile-border vertices kept, so that the tiles stitch; vertices in the
// mission's UTM CRS less a round offset, with the DEM's sigma and the
// orthomosaic's colour.
#pragma once

#include <string>
#include <vector>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/mesh/mesh.cc (`seamap mesh --help`, configs/default.yaml).
struct MeshOptions {
  double max_error_m, max_error_sigma, max_normal_change_deg;
  int tile_cells, threads;
  double texel_scale;
  int atlas_max_px;
  double view_smoothness;
  bool level_seams;
  std::string colour_correction;
  int preview_px, lod_tile_cells;
  std::string surface;
  double points_voxel_m, points_trim_m;
  int poisson_depth;

  MeshOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct MeshSummary {
  long vertices = 0, faces = 0;
  long full_faces = 0;           // faces before decimation: the full-resolution grid mesh's (or the trimmed Poisson surface's)
  long points_used = 0;          // surface points: dense points reconstructed (thinned, in the tiles and their margins)
  int tiles = 0;
  double max_error_m = 0;        // the decimation bound used
  long textured_faces = 0;
  int charts = 0;
  int atlases = 0;                          // the finest tiles' atlases (the OBJ's materials)
  int atlas_width = 0, atlas_height = 0;    // the largest
  double texel_scale = 0;                   // the smallest used
  // Median colour step across chart seams (grey levels), per finest tile,
  // averaged weighted by the tiles' faces.
  double seam_step_raw = 0, seam_step_levelled = 0;
  // The same across the finest tiles' edges, at the vertices two tiles
  // share: each tile levelled alone, and to its neighbours' colours.
  long tile_seam_vertices = 0;
  double tile_seam_step_raw = 0, tile_seam_step_levelled = 0;  // medians
  double tile_seam_step_raw_p90 = 0, tile_seam_step_levelled_p90 = 0;  // 90th percentiles
  int lod_levels = 0, lod_tiles = 0;
  double wall_time_s = 0, faces_per_s = 0;  // full-resolution faces processed per second
};

// After `seamap dem` and `seamap ortho`: writes OUT/products/mesh.ply
// (binary; vertex colour and sigma), mesh.obj + mesh.mtl (textured by the
// finest tiles' atlases), mesh.georef.json, mesh.prj, mesh_preview.png, the
// levels of detail (tiles/ with index.json) and OUT/work/mesh/manifest.json.
// Throws IoError for a missing DEM or image, InputError for a DEM without
// CRS or without elevations.
// Runs the steps below in one process.
MeshSummary RunMesh(const MeshOptions& options, const Workspace& workspace);

// The stage's steps, each a workflow job (files: MeshFiles), whose products
// are the same bytes as RunMesh's:
// 1. the plan: the build tiles ("<bi>_<bj>", returned), and for surface
//    points the points sorted into them;
std::vector<std::string> RunMeshPlan(const MeshOptions& options, const Workspace& workspace);
// 2. one build tile's surface (the grid decimated, or the points' Poisson);
void RunMeshTile(const MeshOptions& options, const Workspace& workspace, const std::string& tile);
// 3. the merge: the tiles' texture, levels of detail and every product.
MeshSummary MergeMesh(const MeshOptions& options, const Workspace& workspace);

}  // namespace seamap
