#include "grid.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/formats/manifest.h"
#include "seamap/geo/raster.h"
#include "grid_filters.h"

namespace seamap::dem {
namespace {

int64_t FloorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

constexpr float kNaN = NAN;

}  // namespace

std::string Source::Name() const { return stereo ? "stereo" : fmt::format("{}@{}", path, sigma_m); }

bool ParseSources(const std::string& text, std::vector<Source>* sources, std::string* why) {
  sources->clear();
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string item = Trim(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    start = comma == std::string::npos ? text.size() + 1 : comma + 1;
    if (item.empty()) continue;
    Source s;
    if (item == "stereo") {
      s.stereo = true;
      if (std::any_of(sources->begin(), sources->end(), [](const Source& o) { return o.stereo; })) {
        return *why = "sources: 'stereo' listed twice", false;
      }
    } else {
      const size_t at = item.rfind('@');
      if (at == std::string::npos || at == 0) {
        return *why = "sources: '" + item + "': expected stereo or PATH@SIGMA_M", false;
      }
      s.path = item.substr(0, at);
      char* end = nullptr;
      const std::string sigma = item.substr(at + 1);
      s.sigma_m = std::strtod(sigma.c_str(), &end);
      if (sigma.empty() || *end != '\0' || !(s.sigma_m > 0) || !std::isfinite(s.sigma_m)) {
        return *why = "sources: '" + item + "': the sigma after '@' must be a positive number of metres", false;
      }
      std::string ext = fs::path(s.path).extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if (ext == ".tif" || ext == ".tiff") {
        s.raster = true;
      } else if (ext != ".ply" && ext != ".xyz" && ext != ".txt" && ext != ".csv") {
        return *why = "sources: '" + s.path + "': expected a .tif/.tiff DEM or a .ply/.xyz/.txt/.csv point cloud", false;
      }
    }
    sources->push_back(s);
  }
  if (sources->empty()) return *why = "sources: expected at least one source (stereo, PATH@SIGMA_M)", false;
  if (sources->size() > 32) return *why = "sources: at most 32", false;
  return true;
}

bool ParseEstimator(const std::string& name, Estimator* estimator) {
  static const std::map<std::string, Estimator> kNames = {{"weighted", Estimator::kWeighted},
                                                          {"median", Estimator::kMedian},
                                                          {"mean", Estimator::kMean},
                                                          {"min", Estimator::kMin},
                                                          {"max", Estimator::kMax}};
  const auto it = kNames.find(name);
  if (it == kNames.end()) return false;
  *estimator = it->second;
  return true;
}

CellEstimate EstimateCell(std::vector<CellPoint>& p, Estimator estimator) {
  CellEstimate e;
  const size_t n = p.size();
  e.count = static_cast<int>(n);
  if (n == 0) return e;
  auto by_z = [](const CellPoint& a, const CellPoint& b) { return a.z < b.z; };
  if (estimator == Estimator::kMin || estimator == Estimator::kMax) {
    const auto it = estimator == Estimator::kMin ? std::min_element(p.begin(), p.end(), by_z)
                                       : std::max_element(p.begin(), p.end(), by_z);
    e.z = it->z;
    e.sigma = it->sigma;
    return e;
  }
  const bool weighted = estimator == Estimator::kWeighted;
  auto weight = [&](const CellPoint& q) { return weighted ? 1.0 / (double(q.sigma) * q.sigma) : 1.0; };
  auto independent = [](const CellPoint& q) {
    return std::sqrt(std::max(0.0, double(q.sigma) * q.sigma - double(q.sigma_pose) * q.sigma_pose));
  };
  double sw = 0, swz = 0, sw_pose = 0;
  for (const CellPoint& q : p) {
    const double w = weight(q);
    sw += w;
    swz += w * q.z;
    sw_pose += w * q.sigma_pose;
  }
  const double mean = swz / sw;
  // Groups (pairs): a group's weighted mean has its points' mean sigma.
  std::sort(p.begin(), p.end(), [](const CellPoint& a, const CellPoint& b) { return a.group < b.group; });
  double var = 0, chi2 = 0;
  int groups = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    if (p[i].group >= 0) {
      while (j < n && p[j].group == p[i].group) ++j;
    }
    double gw = 0, gwz = 0, gws = 0;
    for (size_t k = i; k < j; ++k) {
      const double w = weight(p[k]);
      gw += w;
      gwz += w * p[k].z;
      gws += w * independent(p[k]);
    }
    const double gs = std::max(1e-6, gws / gw);
    var += gw * gw * gs * gs;
    chi2 += (gwz / gw - mean) * (gwz / gw - mean) / (gs * gs);
    ++groups;
    i = j;
  }
  var /= sw * sw;
  double z = mean;
  if (estimator == Estimator::kMedian) {
    std::nth_element(p.begin(), p.begin() + n / 2, p.end(), by_z);
    z = p[n / 2].z;
    if (n % 2 == 0) z = 0.5 * (z + std::max_element(p.begin(), p.begin() + n / 2, by_z)->z);
    var *= M_PI / 2;  // the median's efficiency against the mean's, for Gaussian noise
  }
  // The groups' scatter beyond their sigmas (chi-square per degree of freedom).
  if (groups > 1) var *= std::max(1.0, chi2 / (groups - 1));
  const double pose = sw_pose / sw;
  e.z = static_cast<float>(z);
  e.sigma = static_cast<float>(std::sqrt(var + pose * pose));
  return e;
}

std::string TileKey::Id() const { return fmt::format("{}_{}", tx, ty); }

bool ParseTileId(const std::string& id, TileKey* key) {
  long long tx = 0, ty = 0;
  int used = 0;
  if (std::sscanf(id.c_str(), "%lld_%lld%n", &tx, &ty, &used) != 2 || used != static_cast<int>(id.size())) return false;
  *key = {tx, ty};
  return key->Id() == id;
}

int HaloCells(const GridSpec& spec) {
  return spec.options.fill_holes_cells + spec.options.median_filter_cells / 2 + spec.options.window_cells / 2;
}

namespace {

constexpr const char* kBinFormat = "seamap dem bin";
constexpr const char* kPlanFormat = "seamap dem plan";

// The settings a bin and a plan are made with; a mismatch means a rerun.
nlohmann::json Lattice(const GridSpec& spec) {
  return {{"cell_size_m", spec.cell_size_m}, {"tile_cells", spec.options.tile_cells}, {"halo_cells", HaloCells(spec)}};
}

void CheckLattice(const nlohmann::json& j, const GridSpec& spec, const fs::path& path, const char* what) {
  const nlohmann::json want = Lattice(spec);
  for (const auto& [key, value] : want.items()) {
    if (!j.contains(key) || j[key] != value) {
      throw FormatError(path.string(), fmt::format("this {} was made with {} {}, not {}: rerun seamap dem", what, key,
                                                   j.contains(key) ? j[key].dump() : "(none)", value.dump()));
    }
  }
}

}  // namespace

Binner::Binner(const GridSpec& spec, int source, const fs::path& dir)
    : spec_(spec), source_(source), halo_(HaloCells(spec)), staging_(dir) {
  SEAMAP_CHECK(spec.cell_size_m > 0 && spec.options.tile_cells >= 1 && spec.options.tile_cells <= 8192);
  SEAMAP_CHECK(source >= 0 && source < 32);
}

Binner::~Binner() = default;

void Binner::Put(Bin& bin, const TileKey& key, int64_t ix, int64_t iy, BinRecord r) {
  const int64_t t = spec_.options.tile_cells, e = t + 2 * halo_;
  r.cell = static_cast<uint32_t>((ix - (key.tx * t - halo_)) + e * (iy - (key.ty * t - halo_)));
  bin.buffer.push_back(r);
  if (++buffered_ >= spec_.buffer_points) Flush();
}

void Binner::Add(double x, double y, float z, float sigma, float sigma_pose, int32_t group) {
  const int64_t t = spec_.options.tile_cells;
  const auto ix = static_cast<int64_t>(std::floor(x / spec_.cell_size_m));
  const auto iy = static_cast<int64_t>(std::floor(y / spec_.cell_size_m));
  ix_min_ = std::min(ix_min_, ix);
  ix_max_ = std::max(ix_max_, ix);
  iy_min_ = std::min(iy_min_, iy);
  iy_max_ = std::max(iy_max_, iy);
  ++points_;
  const BinRecord r{0, z, sigma, sigma_pose, group};
  // The tiles whose area with its halo holds the cell: mostly one.
  const int64_t tx0 = FloorDiv(ix - halo_, t), tx1 = FloorDiv(ix + halo_, t);
  const int64_t ty0 = FloorDiv(iy - halo_, t), ty1 = FloorDiv(iy + halo_, t);
  if (tx0 == tx1 && ty0 == ty1) {
    // Consecutive points mostly fall in one tile: skip the map lookup then.
    const TileKey key{tx0, ty0};
    if (!last_bin_ || !(key == last_key_)) {
      last_bin_ = &bins_[key];
      last_key_ = key;
    }
    Put(*last_bin_, key, ix, iy, r);
    return;
  }
  for (int64_t ty = ty0; ty <= ty1; ++ty) {
    for (int64_t tx = tx0; tx <= tx1; ++tx) Put(bins_[{tx, ty}], {tx, ty}, ix, iy, r);
  }
}

void Binner::AddCloud(const DenseCloud& cloud) {
  const Timer timer;
  for (size_t i = 0; i < cloud.size(); ++i) {
    Add(cloud.xyz[i].x() + cloud.offset_m.x(), cloud.xyz[i].y() + cloud.offset_m.y(),
        static_cast<float>(cloud.xyz[i].z() + cloud.offset_m.z()), cloud.sigma_m[i], cloud.sigma_pose_m[i],
        cloud.pair[i]);
  }
  seconds_ += timer.ElapsedSeconds();
}

void Binner::AddPoints(const std::vector<Eigen::Vector3d>& points, double sigma_m) {
  const Timer timer;
  for (const Eigen::Vector3d& p : points) {
    Add(p.x(), p.y(), static_cast<float>(p.z()), static_cast<float>(sigma_m), 0.f, -1);
  }
  seconds_ += timer.ElapsedSeconds();
}

void Binner::Flush() {
  for (auto& [key, bin] : bins_) {
    if (bin.buffer.empty()) continue;
    const fs::path file = staging_.path() / (key.Id() + ".bin");
    std::ofstream out(file, std::ios::binary | std::ios::app);
    out.write(reinterpret_cast<const char*>(bin.buffer.data()),
              static_cast<std::streamsize>(bin.buffer.size() * sizeof(BinRecord)));
    out.close();
    if (!out) throw IoError(file.string(), "cannot write the tile's points");
    bin.count += static_cast<long>(bin.buffer.size());
    std::vector<BinRecord>().swap(bin.buffer);
  }
  buffered_ = 0;
}

void Binner::Finish() {
  const Timer timer;
  Flush();
  nlohmann::json tiles = nlohmann::json::array();
  for (const auto& [key, bin] : bins_) tiles.push_back({key.tx, key.ty, bin.count});
  nlohmann::json index = Lattice(spec_);
  index["format"] = kBinFormat;
  index["source"] = source_;
  index["source_name"] = spec_.sources.at(static_cast<size_t>(source_)).Name();
  index["points"] = points_;
  if (points_ > 0) index["extent_cells"] = {ix_min_, iy_min_, ix_max_, iy_max_};
  index["tiles"] = tiles;
  index["seconds"] = seconds_ + timer.ElapsedSeconds();
  WriteFileAtomic(staging_.path() / "index.json", index.dump(1) + "\n");
  staging_.Commit();
}

GridPlan PlanGrid(const GridSpec& spec, const std::vector<fs::path>& bins,
                  const std::vector<std::optional<cv::Vec4d>>& raster_extents) {
  GridPlan plan;
  plan.cell_size_m = spec.cell_size_m;
  plan.epsg = spec.epsg;
  plan.tile_cells = spec.options.tile_cells;
  plan.halo = HaloCells(spec);
  plan.bins = bins;
  int64_t ix_min = INT64_MAX, ix_max = INT64_MIN, iy_min = INT64_MAX, iy_max = INT64_MIN;
  std::set<TileKey> tiles;
  for (const fs::path& dir : bins) {
    const fs::path path = dir / "index.json";
    if (!fs::exists(path)) throw IoError(path.string(), "missing: the bin's job did not finish (rerun seamap dem)");
    const nlohmann::json j = ReadJsonFile(path);
    if (j.value("format", "") != kBinFormat) throw FormatError(path.string(), "not a seamap dem bin index");
    CheckLattice(j, spec, path, "bin");
    const int source = j.at("source").get<int>();
    if (source < 0 || source >= static_cast<int>(spec.sources.size()) ||
        j.value("source_name", "") != spec.sources[static_cast<size_t>(source)].Name()) {
      throw FormatError(path.string(), fmt::format("this bin holds source {} '{}', which is not source {} of the "
                                                   "configured sources: rerun seamap dem",
                                                   source, j.value("source_name", ""), source));
    }
    plan.bin_sources.push_back(source);
    plan.points += j.at("points").get<long>();
    plan.binning_s += j.value("seconds", 0.0);
    if (j.contains("extent_cells")) {
      const std::vector<int64_t> e = j["extent_cells"].get<std::vector<int64_t>>();
      ix_min = std::min(ix_min, e[0]);
      iy_min = std::min(iy_min, e[1]);
      ix_max = std::max(ix_max, e[2]);
      iy_max = std::max(iy_max, e[3]);
    }
    for (const auto& t : j.at("tiles")) tiles.insert({t[0].get<int64_t>(), t[1].get<int64_t>()});
  }
  const double c = spec.cell_size_m;
  bool any_raster = false;
  for (const auto& box : raster_extents) {
    if (!box) continue;
    any_raster = true;
    ix_min = std::min(ix_min, static_cast<int64_t>(std::floor((*box)[0] / c)));
    iy_min = std::min(iy_min, static_cast<int64_t>(std::floor((*box)[1] / c)));
    ix_max = std::max(ix_max, static_cast<int64_t>(std::ceil((*box)[2] / c)) - 1);
    iy_max = std::max(iy_max, static_cast<int64_t>(std::ceil((*box)[3] / c)) - 1);
  }
  if (ix_min > ix_max) throw Error("dem: the sources hold no points (nothing to grid)");
  plan.ix_min = ix_min;
  plan.ix_max = ix_max;
  plan.iy_min = iy_min;
  plan.iy_max = iy_max;
  if (static_cast<double>(plan.Width()) * plan.Height() > 4e9) {
    throw Error(fmt::format("dem: a {} x {} grid of {} m cells is too large; raise cell_size_m", plan.Width(),
                            plan.Height(), c));
  }
  const int64_t t = spec.options.tile_cells;
  if (any_raster) {
    for (int64_t ty = FloorDiv(iy_min, t); ty <= FloorDiv(iy_max, t); ++ty) {
      for (int64_t tx = FloorDiv(ix_min, t); tx <= FloorDiv(ix_max, t); ++tx) tiles.insert({tx, ty});
    }
  }
  // (A tile beyond the extent holds only halo points: nothing of the raster.)
  for (const TileKey& key : tiles) {
    if (key.tx * t <= ix_max && key.tx * t + t - 1 >= ix_min && key.ty * t <= iy_max && key.ty * t + t - 1 >= iy_min) {
      plan.tiles.push_back(key);
    }
  }
  return plan;
}

void WritePlan(const GridPlan& plan, const fs::path& path) {
  nlohmann::json j = {{"format", kPlanFormat},
                      {"cell_size_m", plan.cell_size_m},
                      {"epsg", plan.epsg},
                      {"tile_cells", plan.tile_cells},
                      {"halo_cells", plan.halo},
                      {"extent_cells", {plan.ix_min, plan.iy_min, plan.ix_max, plan.iy_max}},
                      {"width", plan.Width()},
                      {"height", plan.Height()},
                      {"points", plan.points},
                      {"binning_s", plan.binning_s}};
  nlohmann::json bins = nlohmann::json::array(), ids = nlohmann::json::array();
  for (size_t k = 0; k < plan.bins.size(); ++k) {
    bins.push_back({{"id", plan.bins[k].filename().string()}, {"source", plan.bin_sources[k]}});
  }
  for (const TileKey& key : plan.tiles) ids.push_back(key.Id());
  j["bins"] = bins;
  j["tile_ids"] = ids;
  WriteFileAtomic(path, j.dump(1) + "\n");
}

GridPlan ReadPlan(const fs::path& path, const GridSpec& spec, const fs::path& bins_dir) {
  if (!fs::exists(path)) throw IoError(path.string(), "missing: run seamap dem --plan first");
  const nlohmann::json j = ReadJsonFile(path);
  if (j.value("format", "") != kPlanFormat) throw FormatError(path.string(), "not a seamap dem plan");
  CheckLattice(j, spec, path, "plan");
  GridPlan plan;
  plan.cell_size_m = j.at("cell_size_m");
  plan.epsg = j.at("epsg");
  plan.tile_cells = j.at("tile_cells");
  plan.halo = j.at("halo_cells");
  const std::vector<int64_t> e = j.at("extent_cells").get<std::vector<int64_t>>();
  plan.ix_min = e.at(0);
  plan.iy_min = e.at(1);
  plan.ix_max = e.at(2);
  plan.iy_max = e.at(3);
  plan.points = j.at("points");
  plan.binning_s = j.value("binning_s", 0.0);
  for (const auto& b : j.at("bins")) {
    plan.bins.push_back(bins_dir / b.at("id").get<std::string>());
    plan.bin_sources.push_back(b.at("source"));
  }
  for (const auto& id : j.at("tile_ids")) {
    TileKey key;
    if (!ParseTileId(id.get<std::string>(), &key)) throw FormatError(path.string(), "bad tile id " + id.dump());
    plan.tiles.push_back(key);
  }
  return plan;
}

namespace {

// A tile's record holds its source in the cell's top bits.
constexpr int kCellBits = 27;
constexpr uint32_t kCellMask = (1u << kCellBits) - 1;

// Tile `key`'s records from every bin of `plan` (`e` cells a side with its
// halo, `ns` sources), the source in the cell's top bits. Throws IoError
// for a bin whose job did not finish or a file that cannot be read,
// FormatError for one that is not whole records or has a cell outside the tile.
std::vector<BinRecord> ReadTileRecords(const GridPlan& plan, const TileKey& key, int e, size_t ns) {
  std::vector<BinRecord> records;
  for (size_t b = 0; b < plan.bins.size(); ++b) {
    if (!fs::exists(plan.bins[b] / "index.json")) {
      throw IoError((plan.bins[b] / "index.json").string(), "missing: the bin's job did not finish (rerun seamap dem)");
    }
    SEAMAP_CHECK(plan.bin_sources[b] >= 0 && plan.bin_sources[b] < static_cast<int>(ns));
    const fs::path file = plan.bins[b] / (key.Id() + ".bin");
    std::error_code ec;
    const uintmax_t bytes = fs::file_size(file, ec);
    if (ec == std::errc::no_such_file_or_directory) continue;  // the bin has no point in this tile
    if (ec) throw IoError(file.string(), "cannot read the tile's points: " + ec.message());
    if (bytes % sizeof(BinRecord) != 0) {
      throw FormatError(file.string(), fmt::format("{} bytes is not whole {}-byte records", bytes, sizeof(BinRecord)));
    }
    const size_t first = records.size();
    records.resize(first + bytes / sizeof(BinRecord));
    std::ifstream in(file, std::ios::binary);
    in.read(reinterpret_cast<char*>(records.data() + first), static_cast<std::streamsize>(bytes));
    if (!in) throw IoError(file.string(), "cannot read the tile's points");
    const auto source = static_cast<uint32_t>(plan.bin_sources[b]);
    for (size_t k = first; k < records.size(); ++k) {
      if (records[k].cell >= static_cast<uint32_t>(e * e)) {
        throw FormatError(file.string(), fmt::format("record {}: cell {} outside the tile's {} x {} cells", k - first,
                                                     records[k].cell, e, e));
      }
      records[k].cell |= source << kCellBits;
    }
  }
  return records;
}

// A DEM cell's bands from its sources' estimates.
struct FusedCell {
  float z = kNaN, sigma = kNaN, count = 0, source = kNaN;
};

// The fusion of one cell's estimates (one per source; those with points and
// an elevation count): with `priority` the first source's, else their
// inverse-variance weighted mean, the counts summed and the source the most
// precise one.
FusedCell Fuse(const std::vector<CellEstimate>& estimates, bool priority) {
  const size_t ns = estimates.size();
  FusedCell f;
  if (priority) {
    for (size_t s = 0; s < ns; ++s) {
      if (estimates[s].count == 0 || std::isnan(estimates[s].z)) continue;
      f.z = estimates[s].z;
      f.sigma = estimates[s].sigma;
      f.count = static_cast<float>(estimates[s].count);
      f.source = static_cast<float>(s);
      break;
    }
    return f;
  }
  double sw = 0, swz = 0, best = 0;
  for (size_t s = 0; s < ns; ++s) {
    if (estimates[s].count == 0 || std::isnan(estimates[s].z)) continue;
    const double w = 1.0 / (double(estimates[s].sigma) * estimates[s].sigma);
    sw += w;
    swz += w * estimates[s].z;
    f.count += static_cast<float>(estimates[s].count);
    if (w > best) {
      best = w;
      f.source = static_cast<float>(s);
    }
  }
  f.z = static_cast<float>(swz / sw);
  f.sigma = static_cast<float>(1.0 / std::sqrt(sw));
  return f;
}

}  // namespace

void EstimateTile(const GridSpec& spec, const GridPlan& plan, const TileKey& key, const fs::path& tif,
                  const fs::path& info) {
  const Timer timer;
  const int t = spec.options.tile_cells, halo = plan.halo, e = t + 2 * halo;
  const double cell = spec.cell_size_m;
  const size_t ns = spec.sources.size();
  SEAMAP_CHECK(static_cast<int64_t>(e) * e < (int64_t{1} << kCellBits) && ns <= 32);
  std::vector<BinRecord> records = ReadTileRecords(plan, key, e, ns);
  // Counting sort by cell.
  std::vector<uint32_t> start(static_cast<size_t>(e) * e + 1, 0);
  for (const BinRecord& r : records) ++start[(r.cell & kCellMask) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<BinRecord> sorted(records.size());
  {
    std::vector<uint32_t> next(start.begin(), start.end() - 1);
    for (const BinRecord& r : records) sorted[next[r.cell & kCellMask]++] = r;
  }
  std::vector<BinRecord>().swap(records);
  // The tile with its halo as a raster (row 0 north); raster sources resampled onto it.
  GeoRaster area;
  area.x0 = static_cast<double>(key.tx * t - halo) * cell;
  area.y0 = static_cast<double>(key.ty * t + t + halo) * cell;
  area.cell_size_m = cell;
  area.epsg = spec.epsg;
  std::vector<cv::Mat> warped(ns);
  for (size_t s = 0; s < ns; ++s) {
    if (spec.sources[s].raster) warped[s] = WarpToGrid(spec.sources[s].path, 1, area, e, e);
  }
  Estimator estimator = Estimator::kWeighted;
  SEAMAP_CHECK(ParseEstimator(spec.options.estimator, &estimator));
  const bool priority = spec.options.fusion == "priority";
  std::vector<cv::Mat> bands(4);
  for (cv::Mat& b : bands) b = cv::Mat(e, e, CV_32F, cv::Scalar(kNaN));
  std::vector<std::vector<CellPoint>> per_source(ns);
  std::vector<CellEstimate> estimates(ns);
  for (int64_t cell_index = 0; cell_index < int64_t{e} * e; ++cell_index) {
    const int lc = static_cast<int>(cell_index % e), lr = static_cast<int>(cell_index / e);
    const int row = e - 1 - lr;
    bool any = false;
    for (size_t s = 0; s < ns; ++s) {
      per_source[s].clear();
      if (warped[s].empty()) continue;
      const float v = warped[s].at<float>(row, lc);
      if (!std::isnan(v)) {
        estimates[s] = {v, static_cast<float>(spec.sources[s].sigma_m), 1};
        any = true;
      } else {
        estimates[s] = {};
      }
    }
    for (uint32_t k = start[cell_index]; k < start[cell_index + 1]; ++k) {
      const BinRecord& r = sorted[k];
      per_source[r.cell >> kCellBits].push_back({r.z, r.sigma, r.sigma_pose, r.group});
    }
    for (size_t s = 0; s < ns; ++s) {
      if (spec.sources[s].raster) continue;
      estimates[s] = CellEstimate();
      if (static_cast<int>(per_source[s].size()) < spec.options.min_points) continue;
      estimates[s] = EstimateCell(per_source[s], estimator);
      any = true;
    }
    if (!any) continue;
    const FusedCell fused = Fuse(estimates, priority);
    bands[kElevation].at<float>(row, lc) = fused.z;
    bands[kSigma].at<float>(row, lc) = fused.sigma;
    bands[kCount].at<float>(row, lc) = fused.count;
    bands[kSource].at<float>(row, lc) = fused.source;
  }
  const double estimation_s = timer.ElapsedSeconds();
  // Filters over the tile and the traversability window's reach, then the
  // classes over the tile: what a whole-survey pass gives at these cells.
  const int th = spec.options.window_cells / 2;
  const cv::Rect tile(halo, halo, t, t);
  long median_filtered = 0, filled = 0;
  if (spec.options.median_filter_cells > 0 || spec.options.fill_holes_cells > 0) {
    PostProcess(spec, &bands, cv::Rect(halo - th, halo - th, t + 2 * th, t + 2 * th), tile, &median_filtered, &filled);
  }
  GeoRaster out;
  out.x0 = static_cast<double>(key.tx * t) * cell;
  out.y0 = static_cast<double>(key.ty * t + t) * cell;
  out.cell_size_m = cell;
  out.epsg = spec.epsg;
  out.band_names = {"elevation_m", "sigma_m", "count", "source", "class"};
  for (const cv::Mat& b : bands) out.bands.push_back(b(tile).clone());
  out.bands.push_back(Traversability(spec, bands[kElevation], tile));
  WriteGeoTiff(out, tif.string());
  const nlohmann::json figures = {{"tile", key.Id()},
                                  {"median_filtered_cells", median_filtered},
                                  {"filled_cells", filled},
                                  {"points_and_halo", sorted.size()},
                                  {"estimation_s", estimation_s},
                                  {"seconds", timer.ElapsedSeconds()}};
  WriteFileAtomic(info, figures.dump(1) + "\n");
}

GridResult MergeTiles(const GridSpec& spec, const GridPlan& plan,
                      const std::function<fs::path(const TileKey&)>& tile_path,
                      const std::function<fs::path(const TileKey&)>& tile_info, const fs::path& scratch_dir,
                      const ProductPaths& products) {
  const int64_t t = plan.tile_cells;
  const double cell = plan.cell_size_m;
  GridResult result;
  result.points = plan.points;
  result.width = plan.Width();
  result.height = plan.Height();
  result.tiles = static_cast<int>(plan.tiles.size());
  result.binning_s = plan.binning_s;
  GeoRaster grid;
  grid.x0 = static_cast<double>(plan.ix_min) * cell;
  grid.y0 = static_cast<double>(plan.iy_max + 1) * cell;
  grid.cell_size_m = cell;
  grid.epsg = plan.epsg;
  std::string source_names;
  for (size_t s = 0; s < spec.sources.size(); ++s) {
    source_names += fmt::format("{}{} {}", s ? ", " : "", s,
                                spec.sources[s].stereo ? "stereo" : fs::path(spec.sources[s].path).filename().string());
  }
  grid.band_names = {"elevation_m", "sigma_m", "count", "source (" + source_names + ")"};
  fs::create_directories(scratch_dir);
  GeoTiffScratch final_grid((scratch_dir / ".grid.tmp.tif").string(), grid, result.width, result.height);
  GeoRaster class_grid = grid;
  class_grid.band_names = {"class (0 unknown, 1 navigable, 2 obstacle)"};
  GeoTiffScratch classes((scratch_dir / ".traversability.tmp.tif").string(), class_grid, result.width, result.height,
                         true);
  Progress progress("dem: merge tiles", static_cast<int64_t>(plan.tiles.size()));
  for (const TileKey& key : plan.tiles) {
    const fs::path tif = tile_path(key), info = tile_info(key);
    for (const fs::path& p : {tif, info}) {
      if (!fs::exists(p)) throw IoError(p.string(), "missing: tile " + key.Id() + "'s job did not finish (rerun it)");
    }
    const nlohmann::json figures = ReadJsonFile(info);
    result.median_filtered_cells += figures.at("median_filtered_cells").get<long>();
    result.filled_cells += figures.at("filled_cells").get<long>();
    result.estimation_s += figures.value("estimation_s", 0.0);
    result.tiles_s += figures.value("seconds", 0.0);
    const GeoRaster tile = ReadGeoTiff(tif.string());
    if (tile.bands.size() != 5 || tile.Width() != t || tile.Height() != t) {
      throw FormatError(tif.string(), fmt::format("expected 5 bands of {} x {} cells", t, t));
    }
    const int col0 = static_cast<int>(key.tx * t - plan.ix_min), row0 = static_cast<int>(plan.iy_max - (key.ty * t + t - 1));
    const cv::Rect in_raster = cv::Rect(col0, row0, static_cast<int>(t), static_cast<int>(t)) &
                               cv::Rect(0, 0, result.width, result.height);
    if (in_raster.empty()) continue;
    const cv::Rect part = in_raster - cv::Point(col0, row0);
    std::vector<cv::Mat> values;
    for (int b = 0; b < 4; ++b) values.push_back(tile.bands[b](part));
    final_grid.Write(in_raster.x, in_raster.y, values);
    const cv::Mat cls = tile.bands[4](part);
    result.navigable += cv::countNonZero(cls == 1.f);
    result.obstacle += cv::countNonZero(cls == 2.f);
    classes.Write(in_raster.x, in_raster.y, {cls});
    progress.Tick();
  }
  progress.Finish();
  result.gridding_s = result.binning_s + result.estimation_s;
  final_grid.Flush();
  final_grid.SaveCog(products.dem.string());
  classes.Flush();
  classes.SaveCog(products.traversability.string());

  // Statistics, over the raster in row-major windows.
  const int tw = static_cast<int>(t);
  result.cells_per_source.assign(spec.sources.size(), 0);
  std::vector<float> sigmas;
  result.min_elevation_m = 1e30;
  result.max_elevation_m = -1e30;
  for (int r0 = 0; r0 < result.height; r0 += tw) {
    for (int c0 = 0; c0 < result.width; c0 += tw) {
      const std::vector<cv::Mat> bands =
          final_grid.Read(c0, r0, std::min(tw, result.width - c0), std::min(tw, result.height - r0));
      for (int r = 0; r < bands[kElevation].rows; ++r) {
        for (int c = 0; c < bands[kElevation].cols; ++c) {
          const float z = bands[kElevation].at<float>(r, c);
          if (std::isnan(z)) continue;
          ++result.cells;
          result.min_elevation_m = std::min(result.min_elevation_m, double(z));
          result.max_elevation_m = std::max(result.max_elevation_m, double(z));
          if ((result.cells % 7) == 0) sigmas.push_back(bands[kSigma].at<float>(r, c));
          const float s = bands[kSource].at<float>(r, c);
          if (!std::isnan(s)) ++result.cells_per_source[static_cast<size_t>(s)];
        }
      }
    }
  }
  if (!sigmas.empty()) {
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    result.median_sigma_m = sigmas[sigmas.size() / 2];
  }
  if (result.cells == 0) result.min_elevation_m = result.max_elevation_m = NAN;
  WriteHillshadeCog(products.dem.string(), products.hillshade.string());
  cv::Mat shade = ReadRasterOverview(products.hillshade.string(), 1, spec.options.preview_px);
  shade.setTo(NAN, shade == 0.f);
  const cv::Mat elevation = ReadRasterOverview(products.dem.string(), 1, spec.options.preview_px);
  if (shade.size() != elevation.size()) cv::resize(shade, shade, elevation.size());
  WritePreview(elevation, shade, products.preview);
  return result;
}

}  // namespace seamap::dem
