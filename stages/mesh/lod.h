// The textured OBJ writer and the levels of detail (OUT/products/tiles/): the
// mesh cut into square tiles, each level twice the tile edge and twice the
// geometric error of the next finer one, every tile an OBJ with its own
// texture atlas, and an index a viewer pages by.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "seamap/camera/camera.h"
#include "seamap/core/fs.h"
#include "seamap/formats/camera_views.h"
#include "texture.h"

namespace seamap::mesh {

// `obj` with its .mtl beside it naming `png` (the atlas), through OpenMesh's
// OBJ writer (vertices with normals, per-corner texture coordinates); written
// in a scratch folder beside `obj`, then renamed.
void WriteTexturedObj(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                      const TextureResult& texture, const fs::path& obj, const fs::path& png);

struct LodSettings {
  double tile_m = 0;              // the finest level's tile edge (m, > 0)
  double finest_error_m = 0;      // the finest level's bound (the mesh's own, against the DEM)
  double max_normal_change_deg = 60;
  TextureSettings texture;        // the finest level's; coarser levels halve texel_scale per level
};

// Writes `dir` (replacing it): L<level>/<i>_<j>.obj (+ .mtl, .png) and
// index.json. Level L-1 (the finest) is the mesh itself cut by face
// centroid; level l is decimated from the finest mesh within its tile (tile
// edges kept, so that neighbours meet without cracks) to 2^(L-1-l) times the
// finest bound. `vertices` as in the products (UTM less `offset`), `ned`
// the same in the views' frame. Returns the index.
nlohmann::json WriteLevelsOfDetail(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3d>& ned,
                                   const std::vector<std::array<int, 3>>& faces, const PinholeCamera& camera,
                                   const std::vector<CameraView>& views, const LodSettings& settings,
                                   const nlohmann::json& georef, const fs::path& dir);

}  // namespace seamap::mesh
