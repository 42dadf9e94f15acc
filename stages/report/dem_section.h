// The report's dense stereo and DEM section.
#pragma once

#include <string>

#include "seamap/formats/workspace.h"

namespace seamap::report {

// "" before `seamap dem` has run; else the DEM's figures, its colour-relief
// hillshade (coverage: transparent where there is no data), its sigma map and
// the stereo density per pair, as self-contained HTML (images embedded).
// `reference_dem` (optional): a reference elevation (GeoTIFF) whose
// difference the section maps.
std::string DemSection(const Workspace& workspace, const std::string& reference_dem);

// "" before `seamap mesh` has run; else the mesh's figures (faces, bound,
// texture completeness, seam levelling) and its rendered preview.
std::string MeshSection(const Workspace& workspace);

}  // namespace seamap::report
