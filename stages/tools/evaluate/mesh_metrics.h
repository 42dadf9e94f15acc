// The terrain mesh against the simulator's true DEM.
#pragma once

#include <nlohmann/json.hpp>

#include "seamap/core/fs.h"

namespace seamap {

// Distances from the mesh to the true surface (the truth's normal
// distance: its vertical difference times the cosine of its slope) at every
// vertex and face centroid: raw and after the horizontal shift (dx, dy) that
// aligns the DEM the mesh was made from (DemMetrics'). `georef` is the
// mesh's sidecar (its offset). With the textured OBJ (if it exists): the
// texture's completeness, the fraction of faces (and of surface area) whose
// texture coordinates span a triangle (untextured faces have zero UV area).
nlohmann::json MeshMetrics(const fs::path& mesh, const fs::path& georef, const fs::path& obj, const fs::path& truth,
                           double dx, double dy);

}  // namespace seamap
