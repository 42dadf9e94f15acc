// `seamap dense`: dense stereo of every pair (after optimize): disparity by
// semi-global matching, 3-D points in the world from the optimised pose with
// each point's height sigma (disparity noise and the pose covariance), PCL
// thinning and outlier removal; one PLY per chunk of pairs
// (formats/dense_cloud.h), then a manifest over the chunks.
#pragma once

#include <string>

#include "seamap/dense/disparity.h"
#include "seamap/formats/workspace.h"

namespace seamap {

class OptionTable;

struct DenseOptions {
  DisparityOptions disparity;     // the matcher (same `dense` section)
  double min_range_m = 0.3;       // points nearer the left camera are dropped (m, > 0)
  double max_range_m = 30.0;      // ... and farther (m, > min_range_m)
  // A disparity's 1-sigma: the subpixel refinement's own (its window's
  // residual over its gradient energy) with this floor added in quadrature,
  // or `disparity_sigma_px` without refinement (px, > 0).
  double disparity_sigma_floor_px = 0.05;
  double disparity_sigma_px = 0.25;
  int border_px = 4;              // rectified image margin without points (px, >= 0)
  double voxel_gsd = 2.0;         // thinning: one point per voxel of this edge in units of the pair's ground
                                  // sampling distance (median range / focal length), >= 0; 0: off
  int outlier_neighbours = 0;     // statistical outlier removal: neighbours (0: off, else >= 2; small survey:
                                  // 8 cost 3x the time for 2 % lower DEM RMS)
  double outlier_sigma = 3.0;     // ... a point whose mean neighbour distance exceeds the cloud's mean by this
                                  // many standard deviations is removed (> 0)
  int chunk_pairs = 50;           // pairs per chunk (one cloud file and one workflow job each, >= 1)
  int threads = 0;                // pairs in parallel (0: all cores)

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
};

struct DenseSummary {
  int pairs = 0, chunks = 0;
  long points = 0;
  double mean_density = 0;  // valid disparities over the rectified image area
  double wall_time_s = 0;
};

// Chunks of a survey of `pairs` pairs.
int DenseChunkCount(int pairs, const DenseOptions& options);

// Reads the ingest and optimize files of the workspace and writes the cloud
// of chunk `chunk` (-1: every chunk, then the stage manifest). Throws
// InputError/IoError naming the file (an image that cannot be read, a
// missing pose).
DenseSummary RunDense(const DenseOptions& options, const Workspace& workspace, int chunk = -1);
// The stage manifest over the chunks already written (after every chunk's
// own `RunDense`); throws IoError naming a missing chunk.
DenseSummary MergeDense(const DenseOptions& options, const Workspace& workspace);

}  // namespace seamap

namespace CLI {
class App;
}

namespace seamap {

// `seamap dense --out OUT [--chunk K | --merge]`.
void AddDenseCommand(CLI::App* app);
// `seamap disparity LEFT RIGHT --output DISP.tif`: one rectified pair's disparity.
void AddDisparityCommand(CLI::App* app);

}  // namespace seamap
