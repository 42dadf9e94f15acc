// The textured OBJ writer and the levels of detail (OUT/products/tiles/): the
// mesh cut into square tiles, each level twice the tile edge and twice the
// geometric error of the next finer one, every tile an OBJ with its own
// texture atlas, and an index a viewer pages by.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "seamap/camera/camera.h"
#include "seamap/core/fs.h"
#include "seamap/formats/camera_views.h"
#include "ply_stream.h"
#include "texture.h"

namespace seamap::mesh {

// `obj` with its .mtl beside it (naming `map`, the atlas, relative to obj's
// folder), through OpenMesh's OBJ writer: vertices with normals, per-corner
// texture coordinates `uv`. Each file is written atomically.
void WriteTexturedObj(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                      const std::vector<std::array<Eigen::Vector2f, 3>>& uv, const std::string& map,
                      const fs::path& obj);

// The whole mesh's OBJ from its tiles' OBJs (as WriteTexturedObj writes
// them), streamed, so that memory is one line: `obj` and its .mtl, one
// material per tile (tile<k>, whose map is maps[k], relative to obj's
// folder), the tiles' vertices one after the other (a vertex on a tile
// edge appears in each of its tiles). Throws IoError/FormatError naming a tile.
void JoinTileObjs(const std::vector<fs::path>& tiles, const std::vector<std::string>& maps, const fs::path& obj);

// The tiles' layout. The finest level's tiles are squares of `tile_m` from
// the north-west corner `origin` (UTM less the offset), column i eastwards
// and row j southwards, nx by ny of them. The surface is built in tiles
// `build_level` levels above the finest (squares of tile_m * 2^build_level),
// each cut by face centroid into the finest tiles it holds.
struct TileGrid {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double tile_m = 0;
  int nx = 1, ny = 1;
  int build_level = 0;
  // Levels above the finest of the one tile that covers the survey.
  int TopLevel() const {
    int top = 0;
    while (std::max(nx, ny) > (1 << top)) ++top;
    return top;
  }
};

// One build tile's surface, vertices in the products' frame (UTM less the
// offset). A vertex on a build tile's edge is in each tile that holds it,
// with the same id and position: `shared_by` is how many build tiles hold
// it (1 inside a tile); ids are unique across the survey otherwise.
struct SurfacePatch {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<long> id;
  std::vector<uint8_t> shared_by;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<float> sigma;
  std::vector<std::array<int, 3>> faces;  // counter-clockwise seen from their front
  long full_faces = 0;                    // the surface's faces before decimation (for the summary)
};

// Builds build tile (bi, bj); called for up to four tiles at once from
// different threads.
using PatchBuilder = std::function<SurfacePatch(int bi, int bj)>;

struct LodSettings {
  double finest_error_m = 0;      // the finest level's bound (the mesh's own, against its source)
  double max_normal_change_deg = 60;
  bool height_field = true;       // the mesh is a height field (the DEM's): coarser levels stay one
  TextureSettings texture;        // the finest level's; coarser levels halve texel_scale per level
  int threads = 1;                // build tiles built at once
};

struct LodResult {
  nlohmann::json index;
  std::vector<std::string> atlases;  // the finest tiles' atlases (L<n>/<i>_<j>.png; the OBJ beside each)
  long vertices = 0, faces = 0;      // the mesh's (the PLY's: each vertex once)
  long full_faces = 0;               // the build tiles' faces before decimation
  int build_tiles = 0;               // build tiles with faces
  // The finest level's texture: textured faces and charts (sums over its
  // tiles), the largest atlas, the smallest texel scale used, and the seam
  // steps (the tiles' median steps, averaged weighted by their faces).
  long textured_faces = 0;
  int charts = 0;
  int largest_atlas_width = 0, largest_atlas_height = 0;
  double texel_scale = 0;
  double seam_step_raw = 0, seam_step_levelled = 0;
  // Across the finest tiles' edges: the colour step (grey levels, mean of
  // B, G, R) at the vertices tiles share against the first tile's colour
  // there: the images' colours (raw) and the atlases' texels (levelled, as
  // a viewer shows them); medians and 90th percentiles.
  long tile_seam_vertices = 0;
  double tile_seam_step_raw = 0, tile_seam_step_levelled = 0;
  double tile_seam_step_raw_p90 = 0, tile_seam_step_levelled_p90 = 0;  // (their 90th percentiles)
};

// The mesh, its levels of detail and its PLY, a tile at a time: a quadtree
// walked depth first, so that memory holds at most four build tiles and a
// few tiles of each level, never the survey. Each build tile goes to `ply`
// (its edge vertices once) as it is built. Fills `dir` (a new, empty
// folder; the caller renames it into place) with L<level>/<i>_<j>.obj (+
// .mtl, .png) and index.json. The finest level is the build tiles cut by
// face centroid; a tile of a coarser level joins its four children's
// faces and decimates them (the tile's edges kept, so that neighbours meet
// without cracks) by 2^(k-1) finest bounds at k levels above the finest,
// which keeps it within (2^k - 1) finest bounds of the finest mesh's
// vertices. Every tile is textured on its own (the finest tiles' textures
// are the mesh's) from views located by `to_ned` (products' frame -> the
// views' NED), and the finest tiles are drawn into `preview`.
LodResult BuildTileTree(const TileGrid& grid, const PatchBuilder& build,
                        const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& to_ned,
                        const PinholeCamera& camera, const std::vector<CameraView>& views, const LodSettings& settings,
                        const nlohmann::json& georef, const fs::path& dir, PreviewRenderer* preview, PlyStream* ply);

}  // namespace seamap::mesh
