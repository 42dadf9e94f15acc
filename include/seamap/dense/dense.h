// `seamap dense`: dense stereo of every pair (after optimize): disparity by
// semi-global matching, 3-D points in the world from the optimised pose with
// each point's height sigma (disparity noise and the pose covariance), PCL
// thinning and outlier removal; one PLY per chunk of pairs
// (formats/dense_cloud.h), then a manifest over the chunks.
#pragma once

#include <string>
#include <utility>

#include "seamap/core/options.h"
#include "seamap/dense/disparity.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/dense/dense.cc (`seamap dense --help`, configs/default.yaml).
struct DenseOptions {
  DisparityOptions disparity;  // the matcher (same `dense` section)
  double min_range_m, max_range_m, disparity_sigma_floor_px, disparity_sigma_px;
  int border_px;
  double voxel_gsd;
  int outlier_neighbours;
  double outlier_sigma;
  int chunk_pairs, threads;
  // The run's plan (`--chunks N`, not a config key): at least this many
  // chunks. `seamap run` plans them from the survey's pairs before ingest,
  // which may then skip pairs with a bad image: the pairs are then spread
  // evenly over the planned chunks. 0: the pairs' own count.
  int planned_chunks = 0;

  DenseOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct DenseSummary {
  int pairs = 0, chunks = 0;
  long points = 0;
  double mean_density = 0;  // valid disparities over the rectified image area
  double wall_time_s = 0;
};

// Chunks of a survey of `pairs` pairs: ceil(pairs / chunk_pairs), or
// planned_chunks when that is more.
int DenseChunkCount(int pairs, const DenseOptions& options);
// The pairs [first, last) of chunk `chunk`: chunk_pairs each (the last one
// less), or, with more chunks planned than that makes, spread evenly.
std::pair<int, int> DenseChunkPairs(int pairs, const DenseOptions& options, int chunk);

// Reads the ingest and optimize files of the workspace and writes the cloud
// of chunk `chunk` (-1: every chunk, then the stage manifest). Throws
// InputError/IoError naming the file (an image that cannot be read, a
// missing pose).
DenseSummary RunDense(const DenseOptions& options, const Workspace& workspace, int chunk = -1);
// The stage manifest over the chunks already written (after every chunk's
// own `RunDense`); throws IoError naming a missing chunk.
DenseSummary MergeDense(const DenseOptions& options, const Workspace& workspace);

}  // namespace seamap
