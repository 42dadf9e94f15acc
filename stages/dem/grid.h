// The DEM's gridding engine: points binned by tile (in memory up to a
// budget, then spilled to tile files on disk), each tile estimated and fused
// on its own, neighbourhood filters with a halo, so that memory is bounded
// by the budget and a tile whatever the survey's size, and the result is the
// same for any tile size and budget.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/core/fs.h"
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

// A binned point's size (the buffer's unit).
constexpr size_t kBytesPerPoint = 20;

struct GridSpec {
  double cell_size_m = 0.01;
  int epsg = 0;
  int tile_cells = 1024;
  size_t buffer_points = size_t{1} << 25;  // held in memory before spilling to tile files
  std::string estimator = "weighted", fusion = "priority";
  int min_points = 3, median_filter_cells = 0, fill_holes_cells = 0, window_cells = 5, preview_px = 2048;
  double max_slope_deg = 20, max_roughness_m = 0.05;
  std::vector<Source> sources;
};

struct GridResult {
  int width = 0, height = 0, tiles = 0;
  long points = 0, cells = 0, filled_cells = 0, median_filtered_cells = 0, navigable = 0, obstacle = 0;
  std::vector<long> cells_per_source;
  double min_elevation_m = 0, max_elevation_m = 0, median_sigma_m = 0, gridding_s = 0;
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

class Gridder {
 public:
  Gridder(const GridSpec& spec, const fs::path& work_dir);
  ~Gridder();
  Gridder(const Gridder&) = delete;
  Gridder& operator=(const Gridder&) = delete;

  void AddCloud(int source, const DenseCloud& cloud);
  void AddPoints(int source, const std::vector<Eigen::Vector3d>& points, double sigma_m);
  // A raster source's footprint (x_min, y_min, x_max, y_max in the grid's CRS).
  void AddRasterExtent(int source, const cv::Vec4d& box);
  // Estimates every tile and writes the products (COGs and the PNG).
  GridResult Finish(const fs::path& dem, const fs::path& hillshade, const fs::path& preview,
                    const fs::path& traversability);

 private:
  struct Record {
    uint32_t cell_and_source;  // tile-local cell index (low 26 bits), source (high 6)
    float z, sigma, sigma_pose;
    int32_t group;
  };
  static_assert(sizeof(Record) == kBytesPerPoint);
  struct Bin {
    std::vector<Record> buffer;
    fs::path file;
    long count = 0;
  };
  void Add(int source, double x, double y, float z, float sigma, float sigma_pose, int32_t group);
  void Flush();
  // The bin's points (spilled and buffered), leaving it empty.
  void Load(Bin& bin, std::vector<Record>* records);

  GridSpec spec_;
  fs::path dir_;
  std::map<std::pair<int64_t, int64_t>, Bin> bins_;
  size_t buffered_ = 0;
  Bin* last_bin_ = nullptr;  // the tile of the previous point
  int64_t last_tx_ = 0, last_ty_ = 0;
  int64_t ix_min_ = INT64_MAX, ix_max_ = INT64_MIN, iy_min_ = INT64_MAX, iy_max_ = INT64_MIN;
  long points_ = 0;
  double binning_s_ = 0;
};

}  // namespace seamap::dem
