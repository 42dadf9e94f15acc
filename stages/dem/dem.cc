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
#include "seamap/core/stage.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/raster.h"

namespace seamap {

namespace {

bool CheckSources(const DemOptions& o, std::string* why) {
  std::vector<dem::Source> parsed;
  if (dem::ParseSources(o.sources, &parsed, why)) return true;
  *why = "sources: " + *why;
  return false;
}

}  // namespace

const OptionTable& DemOptions::Table() {
  static const OptionTable table = OptionTable("dem", "the DEM, hillshade and traversability (after dense)", {
      {"cell_size_m", &DemOptions::cell_size_m, "m", Range::AtLeast(0), 0,
       "grid cell (0: cell_gsd times the median ground sampling distance)"},
      {"cell_gsd", &DemOptions::cell_gsd, "", Range::Above(0), 3.0,
       "cell in ground sampling distances when cell_size_m is 0"},
      {"estimator", &DemOptions::estimator, "", Choices{"weighted", "median", "mean", "min", "max"}, "weighted",
       "per-cell elevation: weighted (mean weighted by 1/sigma^2), median (the rover paper's), mean, min or max"},
      {"min_points", &DemOptions::min_points, "", Range::AtLeast(1), 3, "points a cell needs"},
      {"sources", &DemOptions::sources, "", Choices{}, "stereo",
       "elevation sources by priority, comma-separated: stereo (the dense clouds), PATH@SIGMA_M (PLY/XYZ clouds "
       "in the mission's UTM CRS, GeoTIFF DEMs in any CRS GDAL can reproject from; SIGMA_M their 1-sigma in "
       "metres)"},
      {"fusion", &DemOptions::fusion, "", Choices{"priority", "weighted"}, "priority",
       "how sources combine per cell: priority (the first source valid in a cell wins) or weighted "
       "(inverse-variance mean of the valid sources)"},
      {"median_filter_cells", &DemOptions::median_filter_cells, "cells", Range::Closed(3, 9).Odd().OrZero("off"), 0,
       "salt-and-pepper: a cell more than 3 sigma from its window's median takes the median"},
      {"fill_holes_cells", &DemOptions::fill_holes_cells, "cells", Range::Closed(0, 100), 0,
       "fill holes up to this many cells across from their rim (0: off)"},
      {"tile_cells", &DemOptions::tile_cells, "cells", Range::Closed(64, 8192), 1024,
       "tile edge: one workflow job per tile (seamap run); memory is bounded by one tile with its halo"},
      {"buffer_mb", &DemOptions::buffer_mb, "MB", Range::Closed(16, 65536), 1024,
       "points a bin job holds in memory between appends to its tiles' files (20 bytes a point; one bin job "
       "per dense chunk)"},
      {"max_slope_deg", &DemOptions::max_slope_deg, "deg", Range::Open(0, 90), 20.0,
       "traversability (1 navigable, 2 obstacle, 0 unknown): steeper cells are obstacles"},
      {"max_roughness_m", &DemOptions::max_roughness_m, "m", Range::Above(0), 0.05,
       "traversability: rougher cells (residual RMS to the window's plane) are obstacles"},
      {"window_cells", &DemOptions::window_cells, "cells", Range::Closed(3, 31).Odd(), 5,
       "traversability: slope and roughness window"},
      {"preview_px", &DemOptions::preview_px, "px", Range::AtLeast(64), 2048, "longer side of the PNG preview"},
  }).CrossCheck(CheckSources);
  return table;
}

DemOptions::DemOptions() { Table().SetDefaults(this); }
bool DemOptions::Check(std::string* why) const { return Table().Check(*this, why); }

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
  spec.options = options;
  spec.cell_size_m = cell;
  spec.epsg = c.info.utm.Epsg();
  spec.buffer_points = static_cast<size_t>(options.buffer_mb) * (size_t{1} << 20) / dem::kBytesPerPoint;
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

  StageManifest manifest("dem", workspace.DemInputs(), workspace.DemOutputs(), DemOptions::Table().Values(options));
  for (const fs::path& p : c.chunks.clouds) manifest.inputs.push_back(p);
  for (const fs::path& p : c.chunks.cloud_infos) manifest.inputs.push_back(p);
  for (const dem::Source& s : c.sources) {
    if (!s.stereo) manifest.inputs.push_back(s.path);
  }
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
  const Timer timer = StartStage("dem", options);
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
