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

#include "seamap/formats/workspace.h"

namespace seamap {

class OptionTable;

struct MeshOptions {
  // Decimation bound: no full-resolution vertex is farther than this from
  // the mesh (m, >= 0; 0: max_error_sigma times the DEM's median sigma).
  double max_error_m = 0;
  // (> 0; small survey: 1 -> 6.1x fewer faces than the grid, mesh RMS 8.3 mm;
  // 1.5 -> 10.2x, 9.1 mm; 2 -> 15.1x, 9.8 mm)
  double max_error_sigma = 1.5;
  double max_normal_change_deg = 60;  // a collapse may turn a face's normal by at most this ((0, 180])
  // Build tile edge (DEM cells, 16..8192; rounded up to lod_tile_cells
  // times a power of two): memory is bounded by four such tiles.
  int tile_cells = 512;
  int threads = 0;                  // tiles decimated (and views textured) in parallel (0: all cores)
  // Texture: each face from its best unoccluded view, charts packed into an
  // atlas per tile of the finest level of detail.
  double texel_scale = 1;           // texels per image pixel at most ((0, 1]); smaller if a tile's atlas would not fit
  int atlas_max_px = 4096;          // longest side of a tile's atlas (px, 256..16384)
  double view_smoothness = 1;       // label smoothing: fewer, larger charts against the best view per face (>= 0)
  bool level_seams = true;          // gains per chart and per-vertex blending at chart seams
  // ortho: the orthomosaic's underwater colour correction (its fitted
  // attenuation, from work/ortho/manifest.json); none.
  std::string colour_correction = "ortho";
  int preview_px = 1600;            // width of the rendered preview PNG (px, 64..8192)
  // Levels of detail (products/tiles/): the finest level's tile edge (DEM
  // cells, 16..8192); each coarser level doubles it and the geometric error.
  int lod_tile_cells = 256;
  // The surface: dem (the DEM's grid mesh, decimated: a height field) or
  // points (PCL's Poisson reconstruction of the dense clouds, tile by tile,
  // trimmed to where points are: full 3-D, for overhangs and steep structure).
  std::string surface = "dem";
  double points_voxel_m = 0;  // points: one per voxel (m, >= 0; 0: the DEM's cell)
  double points_trim_m = 0;   // points: faces farther than this from every point are dropped (m; 0: 2 voxels)
  int poisson_depth = 0;      // points: octree depth (0: from the voxel and the tile; 5..14)

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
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

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap mesh`.
void AddMeshCommand(CLI::App* app);
}  // namespace seamap
