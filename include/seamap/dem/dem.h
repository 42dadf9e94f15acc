// `seamap dem`: the dense clouds (and external point clouds or DEMs) fused
// into a DEM on a north-up grid in the mission's UTM zone, tile by tile so
// that memory is bounded by a tile; its hillshade, a PNG preview and a
// traversability class raster (formats: include/seamap/formats/workspace.h).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "seamap/formats/workspace.h"

namespace seamap {

class OptionTable;

struct DemOptions {
  double cell_size_m = 0;   // grid cell (m, >= 0; 0: cell_gsd times the survey's median ground sampling distance)
  double cell_gsd = 3.0;    // cell in ground sampling distances when cell_size_m is 0 (> 0)
  // Per-cell estimator of the elevation: weighted (mean weighted by 1/sigma^2),
  // median (the rover paper's), mean, min or max.
  std::string estimator = "weighted";
  int min_points = 3;       // a cell needs this many points (>= 1)
  // Elevation sources by priority: "stereo" (the dense clouds) and external
  // files PATH@SIGMA_M (PLY or XYZ point clouds in the mission's UTM CRS,
  // GeoTIFF DEMs in any CRS GDAL can reproject from), comma-separated.
  std::string sources = "stereo";
  // How sources combine per cell: priority (the first source with a valid
  // cell wins) or weighted (inverse-variance mean of the valid sources).
  std::string fusion = "priority";
  int median_filter_cells = 0;  // salt-and-pepper: median of this odd window over the elevation (0: off, else 3..9)
  int fill_holes_cells = 0;     // holes up to this many cells across are filled from their rim (0: off)
  int tile_cells = 1024;        // tile edge (cells, 64..8192): a workflow job each; memory is bounded by one tile with its halo
  // Points a bin (one dense chunk or external cloud) holds in memory between
  // appends to its tiles' files (MB, 16..65536; 20 bytes a point).
  int buffer_mb = 1024;
  // Traversability classes (1 navigable, 2 obstacle, 0 unknown): a cell is an
  // obstacle when the slope over a window exceeds max_slope_deg or the
  // residual RMS to the window's plane exceeds max_roughness_m.
  double max_slope_deg = 20.0;  // (0, 90)
  double max_roughness_m = 0.05;  // (m, > 0)
  int window_cells = 5;         // slope and roughness window (odd, 3..31)
  int preview_px = 2048;        // longer side of the PNG preview (px, >= 64)

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
};

struct DemSummary {
  int width = 0, height = 0, tiles = 0, epsg = 0;
  double cell_size_m = 0;
  long points = 0, cells = 0;  // points gridded, cells with an elevation
  double gridding_s = 0, points_per_s = 0, wall_time_s = 0;
};

// After `seamap dense`: writes OUT/products/dem.tif (bands elevation_m,
// sigma_m, count, source), dem_hillshade.tif, dem_hillshade.png,
// traversability.tif and OUT/work/dem/manifest.json. Throws InputError for a
// survey that is not georeferenced, IoError/FormatError naming a bad cloud
// or source file. Runs the steps below in turn and removes their files.
DemSummary RunDem(const DemOptions& options, const Workspace& workspace);

// The stage's steps, each a workflow job per chunk (files: DemFiles):
// 1. one bin per dense chunk ("chunk_<its id>") and per external point file
//    ("source_<index>"): its points sorted by tile. DemBins lists the bins
//    with the files each reads beside the dense manifest and sidecars.
std::vector<std::pair<std::string, std::vector<fs::path>>> DemBins(const DemOptions& options,
                                                                   const Workspace& workspace, int dense_chunks);
void RunDemBin(const DemOptions& options, const Workspace& workspace, const std::string& bin);
// 2. the plan (grid and tiles) over every bin; returns the tiles' ids.
std::vector<std::string> RunDemPlan(const DemOptions& options, const Workspace& workspace);
// 3. one tile of the plan, estimated, fused, filtered and classed.
void RunDemTile(const DemOptions& options, const Workspace& workspace, const std::string& tile);
// 4. the tiles merged into the products and the stage manifest.
DemSummary MergeDem(const DemOptions& options, const Workspace& workspace);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap dem`.
void AddDemCommand(CLI::App* app);
}  // namespace seamap
