// The textured OBJ writer and the levels of detail (OUT/products/tiles/): the
// mesh cut into square tiles, each level twice the tile edge and twice the
// geometric error of the next finer one, every tile an OBJ with its own
// texture atlas, and an index a viewer pages by.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "seamap/camera/camera.h"
#include "seamap/core/fs.h"
#include "seamap/formats/camera_views.h"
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

struct LodSettings {
  double tile_m = 0;              // the finest level's tile edge (m, > 0)
  double finest_error_m = 0;      // the finest level's bound (the mesh's own, against the DEM)
  double max_normal_change_deg = 60;
  bool height_field = true;       // the mesh is a height field (the DEM's): coarser levels stay one
  TextureSettings texture;        // the finest level's; coarser levels halve texel_scale per level
};

struct LodResult {
  nlohmann::json index;
  std::vector<std::string> atlases;  // the finest tiles' atlases (L<n>/<i>_<j>.png; the OBJ beside each)
  // The finest level's texture: textured faces and charts (sums over its
  // tiles), the largest atlas, the smallest texel scale used, and the seam
  // steps (the tiles' median steps, averaged weighted by their faces).
  long textured_faces = 0;
  int charts = 0;
  int largest_atlas_width = 0, largest_atlas_height = 0;
  double texel_scale = 0;
  double seam_step_raw = 0, seam_step_levelled = 0;
};

// Fills `dir` (a new, empty folder; the caller renames it into place) with
// L<level>/<i>_<j>.obj (+ .mtl, .png) and index.json. Level L-1 (the finest)
// is the mesh itself cut by face centroid; a tile of level l joins its four
// children's faces and decimates them (the tile's edges kept, so that
// neighbours meet without cracks) by 2^(L-2-l) finest bounds, which keeps it
// within (2^(L-1-l) - 1) finest bounds of the finest mesh's vertices. Every
// tile is decimated and textured on its own, so memory is bounded by a tile
// (and the finest tiles' textures are the whole mesh's). `vertices` as in the products (UTM less `offset`),
// `ned` the same in the views' frame. The finest tiles are also drawn into
// `preview`.
LodResult WriteLevelsOfDetail(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3d>& ned,
                              const std::vector<std::array<int, 3>>& faces, const PinholeCamera& camera,
                              const std::vector<CameraView>& views, const LodSettings& settings,
                              const nlohmann::json& georef, const fs::path& dir, PreviewRenderer* preview);

}  // namespace seamap::mesh
