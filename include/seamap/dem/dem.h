// `seamap dem`: the dense clouds (and external point clouds or DEMs) fused
// into a DEM on a north-up grid in the mission's UTM zone, tile by tile so
// that memory is bounded by a tile; its hillshade, a PNG preview and a
// traversability class raster (formats: include/seamap/formats/workspace.h).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/dem/dem.cc (`seamap dem --help`, configs/default.yaml).
struct DemOptions {
  double cell_size_m, cell_gsd;
  std::string estimator;
  int min_points;
  std::string sources, fusion;
  int median_filter_cells, fill_holes_cells, tile_cells, buffer_mb;
  double max_slope_deg, max_roughness_m;
  int window_cells, preview_px;

  DemOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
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
