// DEM accuracy against a true DEM: vertical errors raw and after the best
// horizontal shift, sigma consistency, completeness over the surveyed footprint.
#pragma once

#include <nlohmann/json.hpp>

#include "seamap/formats/workspace.h"

namespace seamap {

// {"cells", "cell_size_m", "raw": {count, bias_m, rms_m, median_abs_m, p95_abs_m,
// rms_error_over_sigma}, "horizontal_shift_m": [dx, dy] (DEM(x) compared with
// truth(x + d)), "aligned": {...}, "rigid_horizontal": {shift_m, yaw_deg,
// about_m, errors: {...}} (the best shift and rotation about the vertical
// through about_m), "completeness": {footprint_cells,
// covered_cells, fraction}} (completeness when the workspace has optimised
// poses). Throws InputError for rasters in different CRSs.
nlohmann::json DemMetrics(const fs::path& dem, const fs::path& truth, const Workspace& workspace);

}  // namespace seamap
