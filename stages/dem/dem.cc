#include "seamap/dem/dem.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <cstring>
#include <map>
#include <optional>
#include <set>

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
  t->Add("tile_cells", &tile_cells, "tile edge (cells, 64..8192): one workflow job per tile; memory is bounded by one tile");
  t->Add("buffer_mb", &buffer_mb, "points a bin job holds in memory between appends to its tiles' files (MB, 16..65536)");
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

// Bin ids: "chunk_<dense chunk id>", "source_<source index>".
constexpr const char* kChunkBin = "chunk_";
constexpr const char* kSourceBin = "source_";

std::vector<dem::Source> Sources(const DemOptions& options) {
  std::vector<dem::Source> sources;
  std::string why;
  if (!dem::ParseSources(options.sources, &sources, &why)) throw OptionError(why);
  return sources;
}

// What every step of the stage reads first: the mission, the sources, the
// dense chunks' sidecars and the grid they give.
struct Context {
  MissionInfo info;
  std::vector<dem::Source> sources;
  DenseChunks chunks;
  double gsd = 0;
  dem::GridSpec spec;
};

Context ReadContext(const DemOptions& options, const Workspace& workspace) {
  Context c;
  const IngestFiles ingest = workspace.Ingest();
  c.info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!c.info.georeferenced) {
    throw InputError(ingest.MissionInfo().string(), 0,
                     "the survey is not georeferenced (camera only): a DEM needs the mission's UTM CRS");
  }
  c.sources = Sources(options);
  // The dense clouds: one per chunk, all of them (seamap dense's manifest names them).
  const bool stereo = std::any_of(c.sources.begin(), c.sources.end(), [](const dem::Source& s) { return s.stereo; });
  if (stereo) c.chunks = ReadDenseChunks(workspace, c.info.utm.Epsg());
  double cell = options.cell_size_m;
  c.gsd = MedianGsd(c.chunks.infos);
  if (cell <= 0) {
    if (!(c.gsd > 0)) throw InputError(workspace.Dense().dir.string(), 0, "no ground sampling distance: set cell_size_m");
    cell = std::max(0.001, std::round(options.cell_gsd * c.gsd * 1000) / 1000);
  }
  dem::GridSpec& spec = c.spec;
  spec.cell_size_m = cell;
  spec.epsg = c.info.utm.Epsg();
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
  spec.sources = c.sources;
  return c;
}

std::vector<std::string> BinIds(const std::vector<dem::Source>& sources, int dense_chunks) {
  std::vector<std::string> ids;
  for (size_t s = 0; s < sources.size(); ++s) {
    if (sources[s].stereo) {
      for (int k = 0; k < dense_chunks; ++k) ids.push_back(kChunkBin + DenseFiles::ChunkId(k));
    } else if (!sources[s].raster) {
      ids.push_back(kSourceBin + std::to_string(s));
    }
  }
  return ids;
}

dem::GridPlan ReadStagePlan(const Context& c, const Workspace& workspace) {
  return dem::ReadPlan(workspace.Dem().Plan(), c.spec, workspace.Dem().BinsDir());
}

}  // namespace

std::vector<std::pair<std::string, std::vector<fs::path>>> DemBins(const DemOptions& options,
                                                                   const Workspace& workspace, int dense_chunks) {
  const std::vector<dem::Source> sources = Sources(options);
  std::vector<std::pair<std::string, std::vector<fs::path>>> bins;
  for (const std::string& id : BinIds(sources, dense_chunks)) {
    if (id.rfind(kSourceBin, 0) == 0) {
      bins.push_back({id, {sources[std::stoul(id.substr(std::strlen(kSourceBin)))].path}});
    } else {
      bins.push_back({id, workspace.DenseChunkOutputs(std::stoi(id.substr(std::strlen(kChunkBin))))});
    }
  }
  return bins;
}

void RunDemBin(const DemOptions& options, const Workspace& workspace, const std::string& bin) {
  const Context c = ReadContext(options, workspace);
  const std::vector<std::string> ids = BinIds(c.sources, static_cast<int>(c.chunks.clouds.size()));
  if (std::find(ids.begin(), ids.end(), bin) == ids.end()) {
    std::string known;
    for (const std::string& id : ids) known += (known.empty() ? "" : ", ") + id;
    throw OptionError("--bin '" + bin + "': expected one of the stage's bins (" + known + ")");
  }
  fs::create_directories(workspace.Dem().BinsDir());
  if (bin.rfind(kSourceBin, 0) == 0) {
    const size_t s = std::stoul(bin.substr(std::strlen(kSourceBin)));
    dem::Binner binner(c.spec, static_cast<int>(s), workspace.Dem().Bin(bin));
    binner.AddPoints(ReadPointFile(c.sources[s].path), c.sources[s].sigma_m);
    binner.Finish();
    return;
  }
  const size_t stereo = static_cast<size_t>(
      std::find_if(c.sources.begin(), c.sources.end(), [](const dem::Source& s) { return s.stereo; }) - c.sources.begin());
  const int k = std::stoi(bin.substr(std::strlen(kChunkBin)));
  dem::Binner binner(c.spec, static_cast<int>(stereo), workspace.Dem().Bin(bin));
  binner.AddCloud(ReadDenseCloud(c.chunks.clouds[k].string(), c.chunks.cloud_infos[k].string()));
  binner.Finish();
}

std::vector<std::string> RunDemPlan(const DemOptions& options, const Workspace& workspace) {
  const Context c = ReadContext(options, workspace);
  std::vector<fs::path> bins;
  for (const std::string& id : BinIds(c.sources, static_cast<int>(c.chunks.clouds.size()))) {
    bins.push_back(workspace.Dem().Bin(id));
  }
  std::vector<std::optional<cv::Vec4d>> extents(c.sources.size());
  for (size_t s = 0; s < c.sources.size(); ++s) {
    if (c.sources[s].raster) extents[s] = RasterExtent(c.sources[s].path, c.spec.epsg);
  }
  const dem::GridPlan plan = dem::PlanGrid(c.spec, bins, extents);
  dem::WritePlan(plan, workspace.Dem().Plan());
  // An earlier plan's bins and tiles that this one has not (other chunks,
  // tile size or extent), and what killed jobs left half-written, would
  // only take disk space.
  std::set<std::string> keep;
  for (const fs::path& b : bins) keep.insert(b.filename().string());
  for (const dem::TileKey& key : plan.tiles) {
    keep.insert(DemFiles::TileName(key.Id()));
    keep.insert(DemFiles::TileInfoName(key.Id()));
  }
  for (const fs::path& dir : {workspace.Dem().BinsDir(), workspace.Dem().TilesDir()}) RemoveEntriesBut(dir, keep);
  spdlog::info("dem: {} x {} cells of {:.3f} m in {} tiles of {} cells, {} points in {} bins", plan.Width(),
               plan.Height(), plan.cell_size_m, plan.tiles.size(), plan.tile_cells, plan.points, bins.size());
  std::vector<std::string> tiles;
  for (const dem::TileKey& key : plan.tiles) tiles.push_back(key.Id());
  return tiles;
}

void RunDemTile(const DemOptions& options, const Workspace& workspace, const std::string& tile) {
  const Context c = ReadContext(options, workspace);
  const dem::GridPlan plan = ReadStagePlan(c, workspace);
  dem::TileKey key;
  if (!dem::ParseTileId(tile, &key) || std::find(plan.tiles.begin(), plan.tiles.end(), key) == plan.tiles.end()) {
    throw OptionError("--tile '" + tile + "': not a tile of the plan " + workspace.Dem().Plan().string() + " (" +
                      std::to_string(plan.tiles.size()) + " tiles)");
  }
  fs::create_directories(workspace.Dem().TilesDir());
  dem::EstimateTile(c.spec, plan, key, workspace.Dem().Tile(tile), workspace.Dem().TileInfo(tile));
}

DemSummary MergeDem(const DemOptions& options, const Workspace& workspace) {
  const Timer timer;
  const Context c = ReadContext(options, workspace);
  const dem::GridPlan plan = ReadStagePlan(c, workspace);
  const DemFiles files = workspace.Dem();
  const ProductFiles products = workspace.Products();
  workspace.CreateDirectories();
  const dem::GridResult r = dem::MergeTiles(
      c.spec, plan, [&](const dem::TileKey& k) { return files.Tile(k.Id()); },
      [&](const dem::TileKey& k) { return files.TileInfo(k.Id()); }, files.dir,
      {products.Dem(), products.DemHillshade(), products.DemPreview(), products.Traversability()});
  DemSummary summary;
  summary.width = r.width;
  summary.height = r.height;
  summary.tiles = r.tiles;
  summary.epsg = c.spec.epsg;
  summary.cell_size_m = c.spec.cell_size_m;
  summary.points = r.points;
  summary.cells = r.cells;
  summary.gridding_s = r.gridding_s;
  summary.points_per_s = r.points / std::max(1e-9, r.gridding_s);

  OptionTable table("dem");
  DemOptions copy = options;
  copy.Bind(&table);
  StageManifest manifest;
  manifest.stage = "dem";
  manifest.inputs = {workspace.Ingest().MissionInfo()};
  for (const fs::path& p : c.chunks.clouds) manifest.inputs.push_back(p);
  for (const fs::path& p : c.chunks.cloud_infos) manifest.inputs.push_back(p);
  for (const dem::Source& s : c.sources) {
    if (!s.stereo) manifest.inputs.push_back(s.path);
  }
  manifest.outputs = workspace.DemOutputs();
  manifest.options = table.Values();
  nlohmann::json names = nlohmann::json::array();
  for (const dem::Source& s : c.sources) names.push_back(s.Name());
  manifest.summary = {{"width", r.width},
                      {"height", r.height},
                      {"tiles", r.tiles},
                      {"epsg", c.spec.epsg},
                      {"cell_size_m", c.spec.cell_size_m},
                      {"median_gsd_m", c.gsd},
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
                      {"binning_s", r.binning_s},
                      {"estimation_s", r.estimation_s},
                      {"tiles_s", r.tiles_s},
                      {"points_per_s", summary.points_per_s}};
  summary.wall_time_s = timer.ElapsedSeconds();
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, files.Manifest());
  spdlog::info("dem: {}x{} cells of {:.3f} m ({} tiles), {} points -> {} cells; gridding {:.2f} M points/s "
               "(binning {:.1f} s, estimation {:.1f} s); tile jobs {:.1f} s, merge {:.1f} s",
               r.width, r.height, c.spec.cell_size_m, r.tiles, r.points, r.cells, summary.points_per_s / 1e6,
               r.binning_s, r.estimation_s, r.tiles_s, summary.wall_time_s);
  return summary;
}

DemSummary RunDem(const DemOptions& options, const Workspace& workspace) {
  LogStageHeading("dem");
  const Timer timer;
  const Context c = ReadContext(options, workspace);
  workspace.CreateDirectories();
  fs::create_directories(workspace.Dem().dir);
  const std::vector<std::string> bins = BinIds(c.sources, static_cast<int>(c.chunks.clouds.size()));
  {
    Progress progress("dem: bin the sources", static_cast<int64_t>(bins.size()));
    for (const std::string& id : bins) {
      RunDemBin(options, workspace, id);
      progress.Tick();
    }
  }
  const std::vector<std::string> tiles = RunDemPlan(options, workspace);
  {
    Progress progress("dem tiles", static_cast<int64_t>(tiles.size()));
    for (const std::string& id : tiles) {
      RunDemTile(options, workspace, id);
      progress.Tick();
    }
  }
  DemSummary summary = MergeDem(options, workspace);
  // Run alone, the stage keeps no step's files: the workflow keeps them, as its jobs' outputs.
  std::error_code ec;
  fs::remove_all(workspace.Dem().BinsDir(), ec);
  fs::remove_all(workspace.Dem().TilesDir(), ec);
  fs::remove(workspace.Dem().Plan(), ec);
  summary.wall_time_s = timer.ElapsedSeconds();
  return summary;
}

}  // namespace seamap
