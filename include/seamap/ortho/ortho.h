// `seamap ortho`: the orthomosaic. Every DEM cell coloured from the images
// that see it at their optimised poses, the most nadir, nearest and sharpest
// weighted most, feathered towards image borders so that seams blend; an
// RGBA Cloud Optimized GeoTIFF on the DEM's grid (or finer).
#pragma once

#include <string>

#include "seamap/formats/workspace.h"

namespace seamap {

class OptionTable;

struct OrthoOptions {
  int oversample = 3;          // output cells per DEM cell along each axis (1..8; 3: the DEM's 3 GSD cells at the GSD)
  int views = 3;               // images blended per cell, the best first (1..16)
  double nadir_power = 8;      // view weight: cos(off-nadir angle)^this (>= 0), times sharpness and 1/range^2
  double feather = 0.15;       // weight ramps from 0 at the image border over this fraction of its size ((0, 0.5])
  // Underwater colour correction: none, or attenuation (each channel scaled
  // by exp(beta_c * (range - median range)), beta_c fitted to the survey's
  // samples: light lost over the water path).
  std::string colour_correction = "none";
  int tile_cells = 1024;       // tile edge (output cells, 64..8192): memory is bounded by a tile and the image cache
  int cache_images = 128;      // decoded images kept (>= 4)
  int preview_px = 2048;       // longer side of the PNG preview (px, >= 64)

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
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

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap ortho`.
void AddOrthoCommand(CLI::App* app);
}  // namespace seamap
