// The DEM's gridding engine, in the three steps that the workflow runs as
// jobs per chunk (and `seamap dem` alone runs in turn):
//  1. Binner: one source's points (a dense chunk, an external cloud) sorted
//     by DEM tile into files, each tile's file with the points of its halo,
//     held in memory up to a budget between appends;
//  2. PlanGrid: the grid (extent, cell, tiles) from every bin's index;
//  3. EstimateTile: one tile with its halo estimated, fused, filtered and
//     classed, from its files in every bin;
//  4. MergeTiles: the tiles into the products (COGs, hillshade, preview).
// Memory is bounded by the budget and a tile whatever the survey's size, and
// the result is the same for any tile size and budget.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/core/fs.h"
#include "seamap/dem/dem.h"
#include "seamap/formats/dense_cloud.h"

namespace seamap::dem {

// One elevation source: the dense stereo clouds, or an external file with its sigma.
struct Source {
  bool stereo = false;
  bool raster = false;  // GeoTIFF (else a PLY/XYZ point cloud)
  std::string path;
  double sigma_m = 0;
  std::string Name() const;
};
// "stereo, laser.tif@0.02, mb.xyz@0.1" -> sources; false with the reason.
bool ParseSources(const std::string& text, std::vector<Source>* sources, std::string* why);

// A binned point, as the tile files hold it: its cell in the tile with its
// halo (column + row * (tile_cells + 2 halo), rows from the south).
struct BinRecord {
  uint32_t cell;
  float z, sigma, sigma_pose;
  int32_t group;
};
// A binned point's size (the buffer's unit).
constexpr size_t kBytesPerPoint = sizeof(BinRecord);
static_assert(kBytesPerPoint == 20);

struct GridSpec {
  DemOptions options;       // the stage's (cell_size_m, buffer_mb and sources resolved below)
  double cell_size_m = 0;   // the cell edge (options.cell_size_m, or from the clouds' GSD)
  int epsg = 0;
  size_t buffer_points = 0;  // held in memory before spilling to tile files
  std::vector<Source> sources;
};

struct GridResult {
  int width = 0, height = 0, tiles = 0;
  long points = 0, cells = 0, filled_cells = 0, median_filtered_cells = 0, navigable = 0, obstacle = 0;
  std::vector<long> cells_per_source;
  double min_elevation_m = 0, max_elevation_m = 0, median_sigma_m = 0, gridding_s = 0;
  // Binning (the bins' jobs), per-cell estimation and the tiles' jobs in all
  // (estimation, filters, classes, their files), summed over the jobs.
  double binning_s = 0, estimation_s = 0, tiles_s = 0;
};

// One cell's points of one source, and what an estimator makes of them:
// elevation and sigma. A stereo pair's points in one cell share their
// matching windows, so their disparity errors are taken as fully correlated
// (a pair counts once); pairs are independent, and their scatter beyond
// their sigmas inflates the result; the pose part (sigma_pose) is not
// reduced by averaging.
struct CellPoint {
  float z, sigma, sigma_pose;
  int32_t group;  // the stereo pair; -1: an independent point (external clouds)
};
struct CellEstimate {
  float z = NAN, sigma = NAN;
  int count = 0;
};
enum class Estimator { kWeighted, kMedian, kMean, kMin, kMax };
// "weighted", "median", "mean", "min", "max"; false for anything else.
bool ParseEstimator(const std::string& name, Estimator* estimator);
CellEstimate EstimateCell(std::vector<CellPoint>& points, Estimator estimator);

// The DEM tile lattice: tile (tx, ty) covers cells ix in [tx t, (tx+1) t),
// iy likewise (iy grows north), cell (ix, iy) covering x in [ix c, (ix+1) c).
struct TileKey {
  int64_t tx = 0, ty = 0;
  std::string Id() const;  // "<tx>_<ty>"
  bool operator<(const TileKey& o) const { return tx != o.tx ? tx < o.tx : ty < o.ty; }
  bool operator==(const TileKey& o) const { return tx == o.tx && ty == o.ty; }
};
// "<tx>_<ty>" -> the key; false for anything else.
bool ParseTileId(const std::string& id, TileKey* key);

// The cells a tile needs beyond its edge: the hole filling's and median
// filter's reach, then the traversability window's.
int HaloCells(const GridSpec& spec);

// Step 1: one source's points into `dir` (replaced when Finish commits it):
// <tx>_<ty>.bin per tile whose area or halo holds points, and index.json.
class Binner {
 public:
  Binner(const GridSpec& spec, int source, const fs::path& dir);
  ~Binner();
  Binner(const Binner&) = delete;
  Binner& operator=(const Binner&) = delete;

  void AddCloud(const DenseCloud& cloud);
  void AddPoints(const std::vector<Eigen::Vector3d>& points, double sigma_m);
  void Finish();

 private:
  struct Bin {
    std::vector<BinRecord> buffer;
    long count = 0;  // records written to the file
  };
  void Add(double x, double y, float z, float sigma, float sigma_pose, int32_t group);
  void Put(Bin& bin, const TileKey& key, int64_t ix, int64_t iy, BinRecord r);
  void Flush();

  GridSpec spec_;
  int source_, halo_;
  StagingDir staging_;
  std::map<TileKey, Bin> bins_;
  size_t buffered_ = 0;
  Bin* last_bin_ = nullptr;  // the previous point's tile, when it was its only one
  TileKey last_key_;
  int64_t ix_min_ = INT64_MAX, ix_max_ = INT64_MIN, iy_min_ = INT64_MAX, iy_max_ = INT64_MIN;
  long points_ = 0;
  double seconds_ = 0;
};

// Step 2. The grid: its cells' extent, its tiles (those with points in their
// area or halo; every tile of the extent when a raster source is fused) and
// the bins that hold them, in source order.
struct GridPlan {
  double cell_size_m = 0;
  int epsg = 0, tile_cells = 0, halo = 0;
  int64_t ix_min = 0, ix_max = 0, iy_min = 0, iy_max = 0;
  std::vector<TileKey> tiles;
  std::vector<fs::path> bins;
  std::vector<int> bin_sources;
  long points = 0;
  double binning_s = 0;

  int Width() const { return static_cast<int>(ix_max - ix_min + 1); }
  int Height() const { return static_cast<int>(iy_max - iy_min + 1); }
};
// From the bins' folders (each made by a Binner with `spec`) and each raster
// source's extent (x_min, y_min, x_max, y_max; empty for other sources).
// Throws FormatError for a bin made with other settings, Error when nothing
// holds a point.
GridPlan PlanGrid(const GridSpec& spec, const std::vector<fs::path>& bins,
                  const std::vector<std::optional<cv::Vec4d>>& raster_extents);
void WritePlan(const GridPlan& plan, const fs::path& path);
// The plan names its bins by folder name: they are read back in `bins_dir`.
// Throws IoError, FormatError (not a plan, or one made with settings other than `spec`'s).
GridPlan ReadPlan(const fs::path& path, const GridSpec& spec, const fs::path& bins_dir);

// Step 3: one tile of the plan to `tif` (bands elevation_m, sigma_m, count,
// source, class over the tile's cells) and `info` (its figures, JSON).
void EstimateTile(const GridSpec& spec, const GridPlan& plan, const TileKey& key, const fs::path& tif,
                  const fs::path& info);

// Step 4: every tile of the plan (tile_path(key), tile_info(key)) into the
// products. Throws IoError naming a tile file that is missing.
struct ProductPaths {
  fs::path dem, hillshade, preview, traversability;
};
GridResult MergeTiles(const GridSpec& spec, const GridPlan& plan,
                      const std::function<fs::path(const TileKey&)>& tile_path,
                      const std::function<fs::path(const TileKey&)>& tile_info, const fs::path& scratch_dir,
                      const ProductPaths& products);

}  // namespace seamap::dem
