// `seamap ortho`: the orthomosaic. Every DEM cell coloured from the images
// that see it at their optimised poses, the most nadir, nearest and sharpest
// weighted most, feathered towards image borders so that seams blend; an
// RGBA Cloud Optimized GeoTIFF on the DEM's grid (or finer).
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/ortho/ortho.cc (`seamap ortho --help`, configs/default.yaml).
struct OrthoOptions {
  int oversample, views;
  double nadir_power, feather;
  std::string colour_correction;
  int tile_cells, cache_images, preview_px;

  OrthoOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct OrthoSummary {
  int width = 0, height = 0;
  long cells = 0;               // coloured cells
  double coverage = 0;          // coloured over DEM cells with an elevation
  double view_disagreement = 0; // median |grey difference| of the two best views where two see a cell
  double wall_time_s = 0;
};

// After `seamap dem`: writes OUT/products/ortho.tif (bands red, green, blue,
// alpha), ortho.png and OUT/work/ortho/manifest.json. Throws InputError for
// a DEM without CRS, IoError naming an image that cannot be read.
OrthoSummary RunOrtho(const OrthoOptions& options, const Workspace& workspace);

}  // namespace seamap
