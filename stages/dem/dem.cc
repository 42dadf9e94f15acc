#include "seamap/dem/dem.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "grid.h"
#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/raster.h"

namespace seamap {

bool DemOptions::Check(std::string* why) const {
  if (!(cell_size_m >= 0)) return *why = "cell_size_m: expected >= 0 (m; 0: from the ground sampling distance)", false;
  if (!(cell_gsd > 0)) return *why = "cell_gsd: expected > 0", false;
  if (estimator != "weighted" && estimator != "median" && estimator != "mean" && estimator != "min" &&
      estimator != "max") {
    return *why = "estimator '" + estimator + "': expected weighted, median, mean, min or max", false;
  }
  if (min_points < 1) return *why = "min_points: expected >= 1", false;
  std::vector<dem::Source> parsed;
  if (!dem::ParseSources(sources, &parsed, why)) return false;
  if (fusion != "priority" && fusion != "weighted") return *why = "fusion '" + fusion + "': expected priority or weighted", false;
  if (median_filter_cells != 0 && (median_filter_cells < 3 || median_filter_cells > 9 || median_filter_cells % 2 == 0)) {
    return *why = "median_filter_cells: expected 0 (off) or odd in 3..9", false;
  }
  if (fill_holes_cells < 0 || fill_holes_cells > 100) return *why = "fill_holes_cells: expected 0..100", false;
  if (tile_cells < 64 || tile_cells > 8192) return *why = "tile_cells: expected 64..8192", false;
  if (buffer_mb < 16 || buffer_mb > 65536) return *why = "buffer_mb: expected 16..65536", false;
  if (!(max_slope_deg > 0 && max_slope_deg < 90)) return *why = "max_slope_deg: expected in (0, 90)", false;
  if (!(max_roughness_m > 0)) return *why = "max_roughness_m: expected > 0 (m)", false;
  if (window_cells < 3 || window_cells > 31 || window_cells % 2 == 0) return *why = "window_cells: expected odd in 3..31", false;
  if (preview_px < 64) return *why = "preview_px: expected >= 64", false;
  return true;
}

void DemOptions::Bind(OptionTable* t) {
  t->Add("cell_size_m", &cell_size_m, "grid cell (m, >= 0; 0: cell_gsd times the median ground sampling distance)");
  t->Add("cell_gsd", &cell_gsd, "cell size in ground sampling distances when cell_size_m is 0 (> 0)");
  t->Add("estimator", &estimator, "per-cell elevation: weighted (1/sigma^2), median, mean, min or max");
  t->Add("min_points", &min_points, "points a cell needs (>= 1)");
  t->Add("sources", &sources,
         "elevation sources by priority, comma-separated: stereo, PATH@SIGMA_M (PLY/XYZ clouds in the UTM CRS, "
         "GeoTIFF DEMs)");
  t->Add("fusion", &fusion, "priority (first valid source) or weighted (inverse-variance mean of the sources)");
  t->Add("median_filter_cells", &median_filter_cells, "salt-and-pepper median window (0: off, else odd 3..9)");
  t->Add("fill_holes_cells", &fill_holes_cells, "fill holes up to this many cells across (0: off, <= 100)");
  t->Add("tile_cells", &tile_cells, "tile edge (cells, 64..8192): memory is bounded by one tile");
  t->Add("buffer_mb", &buffer_mb, "points held in memory before they spill to tile files on disk (MB, 16..65536)");
  t->Add("max_slope_deg", &max_slope_deg, "traversability: steeper cells are obstacles (deg, (0, 90))");
  t->Add("max_roughness_m", &max_roughness_m, "traversability: rougher cells are obstacles (m, > 0)");
  t->Add("window_cells", &window_cells, "traversability: slope and roughness window (cells, odd 3..31)");
  t->Add("preview_px", &preview_px, "longer side of the PNG preview (px, >= 64)");
}

namespace {

// The survey's median ground sampling distance over its pairs (sidecars).
double MedianGsd(const std::vector<nlohmann::json>& infos) {
  std::vector<double> gsd;
  for (const nlohmann::json& info : infos) {
    for (const auto& p : info["pairs"]) {
      if (p.value("gsd_m", 0.0) > 0) gsd.push_back(p["gsd_m"].get<double>());
    }
  }
  if (gsd.empty()) return 0;
  std::nth_element(gsd.begin(), gsd.begin() + gsd.size() / 2, gsd.end());
  return gsd[gsd.size() / 2];
}

}  // namespace

DemSummary RunDem(const DemOptions& options, const Workspace& workspace) {
  LogStageHeading("dem");
  const Timer timer;
  const IngestFiles ingest = workspace.Ingest();
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!info.georeferenced) {
    throw InputError(ingest.MissionInfo().string(), 0,
                     "the survey is not georeferenced (camera only): a DEM needs the mission's UTM CRS");
  }
  std::vector<dem::Source> sources;
  std::string why;
  if (!dem::ParseSources(options.sources, &sources, &why)) throw OptionError(why);

  // The dense clouds: one per chunk, all of them (seamap dense's manifest
  // names them).
  const bool stereo = std::any_of(sources.begin(), sources.end(), [](const dem::Source& s) { return s.stereo; });
  const DenseChunks chunks = stereo ? ReadDenseChunks(workspace, info.utm.Epsg()) : DenseChunks();
  const std::vector<fs::path>& clouds = chunks.clouds;
  const std::vector<fs::path>& cloud_infos = chunks.cloud_infos;
  const std::vector<nlohmann::json>& infos = chunks.infos;
  double cell = options.cell_size_m;
  const double gsd = MedianGsd(infos);
  if (cell <= 0) {
    if (!(gsd > 0)) throw InputError(workspace.Dense().dir.string(), 0, "no ground sampling distance: set cell_size_m");
    cell = std::max(0.001, std::round(options.cell_gsd * gsd * 1000) / 1000);
  }

  dem::GridSpec spec;
  spec.cell_size_m = cell;
  spec.epsg = info.utm.Epsg();
  spec.tile_cells = options.tile_cells;
  spec.buffer_points = static_cast<size_t>(options.buffer_mb) * (size_t{1} << 20) / dem::kBytesPerPoint;
  spec.estimator = options.estimator;
  spec.min_points = options.min_points;
  spec.fusion = options.fusion;
  spec.median_filter_cells = options.median_filter_cells;
  spec.fill_holes_cells = options.fill_holes_cells;
  spec.max_slope_deg = options.max_slope_deg;
  spec.max_roughness_m = options.max_roughness_m;
  spec.window_cells = options.window_cells;
  spec.preview_px = options.preview_px;
  spec.sources = sources;

  workspace.CreateDirectories();
  fs::create_directories(workspace.Dem().dir);
  dem::Gridder gridder(spec, workspace.Dem().dir);
  const Timer gridding;
  // Stereo points first (source index of "stereo"), then external clouds.
  for (size_t s = 0; s < sources.size(); ++s) {
    if (sources[s].stereo) {
      Progress progress("dem: bin dense clouds", static_cast<int64_t>(clouds.size()));
      for (size_t k = 0; k < clouds.size(); ++k) {
        gridder.AddCloud(static_cast<int>(s), ReadDenseCloud(clouds[k].string(), cloud_infos[k].string()));
        progress.Tick();
      }
    } else if (!sources[s].raster) {
      gridder.AddPoints(static_cast<int>(s), ReadPointFile(sources[s].path), sources[s].sigma_m);
    } else {
      gridder.AddRasterExtent(static_cast<int>(s), RasterExtent(sources[s].path, spec.epsg));
    }
  }
  const ProductFiles products = workspace.Products();
  const dem::GridResult r = gridder.Finish(products.Dem(), products.DemHillshade(), products.DemPreview(),
                                           products.Traversability());
  DemSummary summary;
  summary.width = r.width;
  summary.height = r.height;
  summary.tiles = r.tiles;
  summary.epsg = spec.epsg;
  summary.cell_size_m = cell;
  summary.points = r.points;
  summary.cells = r.cells;
  summary.gridding_s = gridding.ElapsedSeconds();
  summary.points_per_s = r.points / std::max(1e-9, r.gridding_s);
  summary.wall_time_s = timer.ElapsedSeconds();

  OptionTable table("dem");
  DemOptions copy = options;
  copy.Bind(&table);
  StageManifest manifest;
  manifest.stage = "dem";
  manifest.inputs = {ingest.MissionInfo()};
  for (const fs::path& p : clouds) manifest.inputs.push_back(p);
  for (const fs::path& p : cloud_infos) manifest.inputs.push_back(p);
  for (const dem::Source& s : sources) {
    if (!s.stereo) manifest.inputs.push_back(s.path);
  }
  manifest.outputs = workspace.DemOutputs();
  manifest.options = table.Values();
  nlohmann::json names = nlohmann::json::array();
  for (const dem::Source& s : sources) names.push_back(s.Name());
  manifest.summary = {{"width", r.width},
                      {"height", r.height},
                      {"tiles", r.tiles},
                      {"epsg", spec.epsg},
                      {"cell_size_m", cell},
                      {"median_gsd_m", gsd},
                      {"points", r.points},
                      {"cells", r.cells},
                      {"filled_cells", r.filled_cells},
                      {"median_filtered_cells", r.median_filtered_cells},
                      {"cells_per_source", r.cells_per_source},
                      {"sources", names},
                      {"fusion", options.fusion},
                      {"estimator", options.estimator},
                      {"elevation_range_m", {r.min_elevation_m, r.max_elevation_m}},
                      {"median_sigma_m", r.median_sigma_m},
                      {"traversability_cells", {{"navigable", r.navigable}, {"obstacle", r.obstacle}}},
                      {"points_per_s", summary.points_per_s}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, workspace.Dem().Manifest());
  spdlog::info("dem: {}x{} cells of {:.3f} m ({} tiles), {} points -> {} cells; gridding {:.2f} M points/s; {:.1f} s",
               r.width, r.height, cell, r.tiles, r.points, r.cells, summary.points_per_s / 1e6, summary.wall_time_s);
  return summary;
}

}  // namespace seamap
