// The report's dense stereo and DEM section.
#pragma once

#include <string>

#include "seamap/formats/workspace.h"

namespace seamap::report {

// "" before `seamap dem` has run; else the DEM's figures, its colour-relief
// hillshade (coverage: transparent where there is no data), its sigma map and
// the stereo density per pair, as self-contained HTML (images embedded).
std::string DemSection(const Workspace& workspace);

}  // namespace seamap::report
