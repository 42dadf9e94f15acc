#include "grid.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/image.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/geo/raster.h"

namespace seamap::dem {
namespace {

int64_t FloorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

constexpr float kNaN = NAN;
enum Band { kElevation = 0, kSigma = 1, kCount = 2, kSource = 3 };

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
  if (sources->size() > 63) return *why = "sources: at most 63", false;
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

Gridder::Gridder(const GridSpec& spec, const fs::path& work_dir) : spec_(spec), dir_(work_dir) {
  SEAMAP_CHECK(spec.cell_size_m > 0 && spec.tile_cells >= 1 && spec.tile_cells <= 8192);
  fs::create_directories(dir_);
}

Gridder::~Gridder() {
  std::error_code ec;
  for (auto& [key, bin] : bins_) {
    if (!bin.file.empty()) fs::remove(bin.file, ec);
  }
}

void Gridder::Add(int source, double x, double y, float z, float sigma, float sigma_pose, int32_t group) {
  const int64_t t = spec_.tile_cells;
  const auto ix = static_cast<int64_t>(std::floor(x / spec_.cell_size_m));
  const auto iy = static_cast<int64_t>(std::floor(y / spec_.cell_size_m));
  const int64_t tx = FloorDiv(ix, t), ty = FloorDiv(iy, t);
  const auto local = static_cast<uint32_t>((ix - tx * t) + t * (iy - ty * t));
  // Consecutive points mostly fall in one tile: skip the map lookup then.
  if (!last_bin_ || tx != last_tx_ || ty != last_ty_) {
    last_bin_ = &bins_[{tx, ty}];
    last_tx_ = tx;
    last_ty_ = ty;
  }
  Bin& bin = *last_bin_;
  bin.buffer.push_back({local | (static_cast<uint32_t>(source) << 26), z, sigma, sigma_pose, group});
  ix_min_ = std::min(ix_min_, ix);
  ix_max_ = std::max(ix_max_, ix);
  iy_min_ = std::min(iy_min_, iy);
  iy_max_ = std::max(iy_max_, iy);
  ++points_;
  if (++buffered_ >= spec_.buffer_points) Flush();
}

void Gridder::AddCloud(int source, const DenseCloud& cloud) {
  const Timer timer;
  for (size_t i = 0; i < cloud.size(); ++i) {
    Add(source, cloud.xyz[i].x() + cloud.offset_m.x(), cloud.xyz[i].y() + cloud.offset_m.y(),
        static_cast<float>(cloud.xyz[i].z() + cloud.offset_m.z()), cloud.sigma_m[i], cloud.sigma_pose_m[i],
        cloud.pair[i]);
  }
  binning_s_ += timer.ElapsedSeconds();
}

void Gridder::AddPoints(int source, const std::vector<Eigen::Vector3d>& points, double sigma_m) {
  const Timer timer;
  for (const Eigen::Vector3d& p : points) {
    Add(source, p.x(), p.y(), static_cast<float>(p.z()), static_cast<float>(sigma_m), 0.f, -1);
  }
  binning_s_ += timer.ElapsedSeconds();
}

void Gridder::AddRasterExtent(int source, const cv::Vec4d& box) {
  (void)source;
  const double c = spec_.cell_size_m;
  ix_min_ = std::min(ix_min_, static_cast<int64_t>(std::floor(box[0] / c)));
  iy_min_ = std::min(iy_min_, static_cast<int64_t>(std::floor(box[1] / c)));
  ix_max_ = std::max(ix_max_, static_cast<int64_t>(std::ceil(box[2] / c)) - 1);
  iy_max_ = std::max(iy_max_, static_cast<int64_t>(std::ceil(box[3] / c)) - 1);
}

void Gridder::Flush() {
  for (auto& [key, bin] : bins_) {
    if (bin.buffer.empty()) continue;
    if (bin.file.empty()) bin.file = dir_ / fmt::format(".bin_{}_{}.tmp", key.first, key.second);
    std::ofstream out(bin.file, std::ios::binary | std::ios::app);
    out.write(reinterpret_cast<const char*>(bin.buffer.data()),
              static_cast<std::streamsize>(bin.buffer.size() * sizeof(Record)));
    if (!out) throw IoError(bin.file.string(), "cannot write the tile's points");
    bin.count += static_cast<long>(bin.buffer.size());
    std::vector<Record>().swap(bin.buffer);
  }
  buffered_ = 0;
}

void Gridder::Load(Bin& bin, std::vector<Record>* records) {
  records->clear();
  if (!bin.file.empty()) {
    records->resize(static_cast<size_t>(bin.count));
    std::ifstream in(bin.file, std::ios::binary);
    in.read(reinterpret_cast<char*>(records->data()), static_cast<std::streamsize>(records->size() * sizeof(Record)));
    if (!in) throw IoError(bin.file.string(), "cannot read the tile's points back");
    in.close();
    std::error_code ec;
    fs::remove(bin.file, ec);
    bin.file.clear();
    bin.count = 0;
  }
  records->insert(records->end(), bin.buffer.begin(), bin.buffer.end());
  std::vector<Record>().swap(bin.buffer);
}

namespace {

// Median filter of isolated spikes (|z - median| > 3 sigma) and hole filling
// on a window with its halo; returns the centre region (`inner`).
void PostProcess(const GridSpec& spec, std::vector<cv::Mat>* bands, const cv::Rect& inner, long* median_count,
                 long* filled_count) {
  cv::Mat& z = (*bands)[kElevation];
  cv::Mat& s = (*bands)[kSigma];
  const int fill = spec.fill_holes_cells;
  if (spec.median_filter_cells > 0) {
    const int h = spec.median_filter_cells / 2;
    // Filter the inner region grown by the fill's reach.
    const cv::Rect region = cv::Rect(inner.x - fill, inner.y - fill, inner.width + 2 * fill, inner.height + 2 * fill) &
                            cv::Rect(h, h, z.cols - 2 * h, z.rows - 2 * h);
    cv::Mat out = z.clone();
    std::vector<float> window;
    for (int r = region.y; r < region.y + region.height; ++r) {
      for (int c = region.x; c < region.x + region.width; ++c) {
        const float v = z.at<float>(r, c);
        if (std::isnan(v)) continue;
        window.clear();
        for (int dr = -h; dr <= h; ++dr) {
          for (int dc = -h; dc <= h; ++dc) {
            const float w = z.at<float>(r + dr, c + dc);
            if (!std::isnan(w)) window.push_back(w);
          }
        }
        std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
        const float m = window[window.size() / 2];
        if (std::abs(v - m) > 3 * s.at<float>(r, c)) {
          out.at<float>(r, c) = m;
          if (inner.contains({c, r})) ++*median_count;
        }
      }
    }
    z = out;
  }
  if (fill > 0) {
    std::vector<cv::Mat> out = {z.clone(), s.clone(), (*bands)[kCount].clone(), (*bands)[kSource].clone()};
    for (int r = inner.y; r < inner.y + inner.height; ++r) {
      for (int c = inner.x; c < inner.x + inner.width; ++c) {
        if (!std::isnan(z.at<float>(r, c))) continue;
        // The nearest valid cell in each axis direction within reach.
        const int dirs[4][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}};
        int dist[4] = {0, 0, 0, 0};
        for (int k = 0; k < 4; ++k) {
          for (int d = 1; d <= fill; ++d) {
            const int rr = r + dirs[k][0] * d, cc = c + dirs[k][1] * d;
            if (rr < 0 || cc < 0 || rr >= z.rows || cc >= z.cols) break;
            if (!std::isnan(z.at<float>(rr, cc))) {
              dist[k] = d;
              break;
            }
          }
        }
        double sw = 0, swz = 0, smax = 0, zmin = 1e30, zmax = -1e30;
        int nearest = -1;
        for (int axis = 0; axis < 2; ++axis) {
          const int a = 2 * axis, b = 2 * axis + 1;
          if (!dist[a] || !dist[b] || dist[a] + dist[b] - 1 > fill) continue;  // the gap is wider than `fill`
          for (int k : {a, b}) {
            const int rr = r + dirs[k][0] * dist[k], cc = c + dirs[k][1] * dist[k];
            const double v = z.at<float>(rr, cc), w = 1.0 / dist[k];
            sw += w;
            swz += w * v;
            smax = std::max(smax, double(s.at<float>(rr, cc)));
            zmin = std::min(zmin, v);
            zmax = std::max(zmax, v);
            if (nearest < 0 || dist[k] < dist[nearest]) nearest = k;
          }
        }
        if (sw == 0) continue;
        out[kElevation].at<float>(r, c) = static_cast<float>(swz / sw);
        out[kSigma].at<float>(r, c) = static_cast<float>(smax + 0.5 * (zmax - zmin));
        out[kCount].at<float>(r, c) = 0;
        out[kSource].at<float>(r, c) =
            (*bands)[kSource].at<float>(r + dirs[nearest][0] * dist[nearest], c + dirs[nearest][1] * dist[nearest]);
        ++*filled_count;
      }
    }
    *bands = out;
  }
}

// Slope and roughness class of each inner cell from a window plane fit.
cv::Mat Traversability(const GridSpec& spec, const cv::Mat& z, const cv::Rect& inner) {
  cv::Mat out(inner.size(), CV_32F, cv::Scalar(0));
  const int h = spec.window_cells / 2;
  const int need = std::max(3, spec.window_cells * spec.window_cells / 2);
  const double tan_max = std::tan(spec.max_slope_deg * M_PI / 180), c = spec.cell_size_m;
  for (int r = inner.y; r < inner.y + inner.height; ++r) {
    for (int col = inner.x; col < inner.x + inner.width; ++col) {
      if (std::isnan(z.at<float>(r, col))) continue;
      Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int n = 0;
      for (int dr = -h; dr <= h; ++dr) {
        for (int dc = -h; dc <= h; ++dc) {
          const int rr = r + dr, cc = col + dc;
          if (rr < 0 || cc < 0 || rr >= z.rows || cc >= z.cols) continue;
          const float v = z.at<float>(rr, cc);
          if (std::isnan(v)) continue;
          const Eigen::Vector3d q(1.0, dc * c, -dr * c);
          a += q * q.transpose();
          b += q * (v - z.at<float>(r, col));
          ++n;
        }
      }
      if (n < need) continue;
      const Eigen::Vector3d plane = a.ldlt().solve(b);
      double rss = 0;
      for (int dr = -h; dr <= h; ++dr) {
        for (int dc = -h; dc <= h; ++dc) {
          const int rr = r + dr, cc = col + dc;
          if (rr < 0 || cc < 0 || rr >= z.rows || cc >= z.cols) continue;
          const float v = z.at<float>(rr, cc);
          if (std::isnan(v)) continue;
          const double e = v - z.at<float>(r, col) - plane.dot(Eigen::Vector3d(1.0, dc * c, -dr * c));
          rss += e * e;
        }
      }
      const bool steep = plane.tail<2>().norm() > tan_max, rough = std::sqrt(rss / n) > spec.max_roughness_m;
      out.at<float>(r - inner.y, col - inner.x) = steep || rough ? 2.f : 1.f;
    }
  }
  return out;
}

// A colour-relief preview: elevation (turbo, 2nd..98th percentile) shaded by
// the hillshade, transparent where there is no data.
void WritePreview(const cv::Mat& elevation, const cv::Mat& shade, const fs::path& path) {
  std::vector<float> values;
  for (int r = 0; r < elevation.rows; ++r) {
    for (int c = 0; c < elevation.cols; ++c) {
      if (!std::isnan(elevation.at<float>(r, c))) values.push_back(elevation.at<float>(r, c));
    }
  }
  cv::Mat out(elevation.size(), CV_8UC4, cv::Scalar(255, 255, 255, 0));
  if (!values.empty()) {
    std::sort(values.begin(), values.end());
    const float lo = values[values.size() / 50], hi = std::max(lo + 1e-6f, values[values.size() * 49 / 50]);
    cv::Mat grey(elevation.size(), CV_8U, cv::Scalar(0));
    for (int r = 0; r < elevation.rows; ++r) {
      for (int c = 0; c < elevation.cols; ++c) {
        const float v = elevation.at<float>(r, c);
        if (!std::isnan(v)) grey.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * (v - lo) / (hi - lo));
      }
    }
    cv::Mat colour;
    cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
    for (int r = 0; r < elevation.rows; ++r) {
      for (int c = 0; c < elevation.cols; ++c) {
        if (std::isnan(elevation.at<float>(r, c))) continue;
        const float sh = shade.at<float>(r, c);
        const double k = 0.35 + 0.65 * (std::isnan(sh) ? 0.7 : sh / 255.0);
        const cv::Vec3b bgr = colour.at<cv::Vec3b>(r, c);
        out.at<cv::Vec4b>(r, c) = cv::Vec4b(cv::saturate_cast<uint8_t>(bgr[0] * k),
                                            cv::saturate_cast<uint8_t>(bgr[1] * k),
                                            cv::saturate_cast<uint8_t>(bgr[2] * k), 255);
      }
    }
  }
  WritePngAtomic(path, out);
}

}  // namespace

GridResult Gridder::Finish(const fs::path& dem_path, const fs::path& hillshade_path, const fs::path& preview_path,
                           const fs::path& traversability_path) {
  Flush();
  if (ix_min_ > ix_max_) throw Error("dem: the sources hold no points (nothing to grid)");
  const int64_t t = spec_.tile_cells;
  const double cell = spec_.cell_size_m;
  GridResult result;
  result.points = points_;
  result.width = static_cast<int>(ix_max_ - ix_min_ + 1);
  result.height = static_cast<int>(iy_max_ - iy_min_ + 1);
  if (static_cast<double>(result.width) * result.height > 4e9) {
    throw Error(fmt::format("dem: a {} x {} grid of {} m cells is too large; raise cell_size_m", result.width,
                            result.height, cell));
  }
  GeoRaster grid;
  grid.x0 = static_cast<double>(ix_min_) * cell;
  grid.y0 = static_cast<double>(iy_max_ + 1) * cell;
  grid.cell_size_m = cell;
  grid.epsg = spec_.epsg;
  std::string source_names;
  for (size_t s = 0; s < spec_.sources.size(); ++s) {
    source_names += fmt::format("{}{} {}", s ? ", " : "", s, spec_.sources[s].stereo ? "stereo" : fs::path(spec_.sources[s].path).filename().string());
  }
  grid.band_names = {"elevation_m", "sigma_m", "count", "source (" + source_names + ")"};
  const Timer gridding;
  auto estimated = std::make_unique<GeoTiffScratch>((dir_ / ".grid.tmp.tif").string(), grid, result.width, result.height);

  // Estimate tile by tile.
  const int64_t tx0 = FloorDiv(ix_min_, t), tx1 = FloorDiv(ix_max_, t), ty0 = FloorDiv(iy_min_, t),
                ty1 = FloorDiv(iy_max_, t);
  const bool any_raster = std::any_of(spec_.sources.begin(), spec_.sources.end(), [](const Source& s) { return s.raster; });
  const size_t ns = spec_.sources.size();
  result.cells_per_source.assign(ns, 0);
  Progress progress("dem tiles", (tx1 - tx0 + 1) * (ty1 - ty0 + 1));
  std::vector<uint32_t> start(static_cast<size_t>(t * t + 1));
  Estimator estimator = Estimator::kWeighted;
  SEAMAP_CHECK(ParseEstimator(spec_.estimator, &estimator));
  const bool priority = spec_.fusion == "priority";
  std::vector<Record> records, sorted;  // reused from tile to tile
  for (int64_t ty = ty0; ty <= ty1; ++ty) {
    for (int64_t tx = tx0; tx <= tx1; ++tx) {
      progress.Tick();
      auto it = bins_.find({tx, ty});
      if (it == bins_.end() && !any_raster) continue;
      ++result.tiles;
      records.clear();
      if (it != bins_.end()) Load(it->second, &records);
      // Counting sort by tile-local cell.
      std::fill(start.begin(), start.end(), 0);
      for (const Record& r : records) ++start[(r.cell_and_source & 0x3FFFFFF) + 1];
      std::partial_sum(start.begin(), start.end(), start.begin());
      sorted.resize(records.size());
      {
        std::vector<uint32_t> next(start.begin(), start.end() - 1);
        for (const Record& r : records) sorted[next[r.cell_and_source & 0x3FFFFFF]++] = r;
      }
      // Raster sources resampled onto this tile.
      GeoRaster tile_grid = grid;
      tile_grid.x0 = static_cast<double>(tx * t) * cell;
      tile_grid.y0 = static_cast<double>(ty * t + t) * cell;
      std::vector<cv::Mat> warped(ns);
      for (size_t s = 0; s < ns; ++s) {
        if (spec_.sources[s].raster) {
          warped[s] = WarpToGrid(spec_.sources[s].path, 1, tile_grid, static_cast<int>(t), static_cast<int>(t));
        }
      }
      std::vector<cv::Mat> bands(4);
      for (cv::Mat& b : bands) b = cv::Mat(static_cast<int>(t), static_cast<int>(t), CV_32F, cv::Scalar(kNaN));
      std::vector<std::vector<CellPoint>> per_source(ns);
      std::vector<CellEstimate> estimates(ns);
      for (int64_t cell_index = 0; cell_index < t * t; ++cell_index) {
        const int lc = static_cast<int>(cell_index % t), lr = static_cast<int>(cell_index / t);
        const int row = static_cast<int>(t) - 1 - lr;
        bool any = false;
        for (size_t s = 0; s < ns; ++s) {
          per_source[s].clear();
          if (warped[s].empty()) continue;
          const float v = warped[s].at<float>(row, lc);
          if (!std::isnan(v)) {
            estimates[s] = {v, static_cast<float>(spec_.sources[s].sigma_m), 1};
            any = true;
          } else {
            estimates[s] = {};
          }
        }
        for (uint32_t k = start[cell_index]; k < start[cell_index + 1]; ++k) {
          const Record& r = sorted[k];
          per_source[r.cell_and_source >> 26].push_back({r.z, r.sigma, r.sigma_pose, r.group});
        }
        for (size_t s = 0; s < ns; ++s) {
          if (spec_.sources[s].raster) continue;
          estimates[s] = CellEstimate();
          if (static_cast<int>(per_source[s].size()) < spec_.min_points) continue;
          estimates[s] = EstimateCell(per_source[s], estimator);
          any = true;
        }
        if (!any) continue;
        float z = kNaN, sigma = kNaN, count = 0, source = kNaN;
        if (priority) {
          for (size_t s = 0; s < ns; ++s) {
            if (estimates[s].count == 0 || std::isnan(estimates[s].z)) continue;
            z = estimates[s].z;
            sigma = estimates[s].sigma;
            count = static_cast<float>(estimates[s].count);
            source = static_cast<float>(s);
            break;
          }
        } else {
          double sw = 0, swz = 0, best = 0;
          for (size_t s = 0; s < ns; ++s) {
            if (estimates[s].count == 0 || std::isnan(estimates[s].z)) continue;
            const double w = 1.0 / (double(estimates[s].sigma) * estimates[s].sigma);
            sw += w;
            swz += w * estimates[s].z;
            count += static_cast<float>(estimates[s].count);
            if (w > best) {
              best = w;
              source = static_cast<float>(s);
            }
          }
          z = static_cast<float>(swz / sw);
          sigma = static_cast<float>(1.0 / std::sqrt(sw));
        }
        bands[kElevation].at<float>(row, lc) = z;
        bands[kSigma].at<float>(row, lc) = sigma;
        bands[kCount].at<float>(row, lc) = count;
        bands[kSource].at<float>(row, lc) = source;
      }
      // The tile's part of the raster.
      const int col0 = static_cast<int>(tx * t - ix_min_), row0 = static_cast<int>(iy_max_ - (ty * t + t - 1));
      const cv::Rect in_raster = cv::Rect(col0, row0, static_cast<int>(t), static_cast<int>(t)) &
                                 cv::Rect(0, 0, result.width, result.height);
      std::vector<cv::Mat> part;
      for (const cv::Mat& b : bands) part.push_back(b(in_raster - cv::Point(col0, row0)));
      estimated->Write(in_raster.x, in_raster.y, part);
    }
  }
  progress.Finish();
  result.gridding_s = binning_s_ + gridding.ElapsedSeconds();
  spdlog::debug("dem: binning {:.2f} s, estimation {:.2f} s", binning_s_, gridding.ElapsedSeconds());

  // Filters with a halo, on a second raster (so every tile reads unfiltered neighbours).
  std::unique_ptr<GeoTiffScratch> filtered;
  const int halo = spec_.fill_holes_cells + spec_.median_filter_cells / 2;
  const int tw = static_cast<int>(t);
  auto for_tiles = [&](const std::function<void(const cv::Rect&)>& f) {
    for (int r0 = 0; r0 < result.height; r0 += tw) {
      for (int c0 = 0; c0 < result.width; c0 += tw) {
        f(cv::Rect(c0, r0, std::min(tw, result.width - c0), std::min(tw, result.height - r0)));
      }
    }
  };
  if (spec_.median_filter_cells > 0 || spec_.fill_holes_cells > 0) {
    estimated->Flush();
    filtered = std::make_unique<GeoTiffScratch>((dir_ / ".filtered.tmp.tif").string(), grid, result.width, result.height);
    for_tiles([&](const cv::Rect& tile) {
      std::vector<cv::Mat> bands = estimated->Read(tile.x - halo, tile.y - halo, tile.width + 2 * halo, tile.height + 2 * halo);
      const cv::Rect inner(halo, halo, tile.width, tile.height);
      PostProcess(spec_, &bands, inner, &result.median_filtered_cells, &result.filled_cells);
      std::vector<cv::Mat> part;
      for (const cv::Mat& b : bands) part.push_back(b(inner));
      filtered->Write(tile.x, tile.y, part);
    });
  }
  GeoTiffScratch& final_grid = filtered ? *filtered : *estimated;
  final_grid.Flush();
  final_grid.SaveCog(dem_path.string());

  // Statistics, traversability.
  GeoRaster class_grid = grid;
  class_grid.band_names = {"class (0 unknown, 1 navigable, 2 obstacle)"};
  GeoTiffScratch classes((dir_ / ".traversability.tmp.tif").string(), class_grid, result.width, result.height, true);
  const int th = spec_.window_cells / 2;
  std::vector<float> sigmas;
  result.min_elevation_m = 1e30;
  result.max_elevation_m = -1e30;
  for_tiles([&](const cv::Rect& tile) {
    const std::vector<cv::Mat> bands = final_grid.Read(tile.x - th, tile.y - th, tile.width + 2 * th, tile.height + 2 * th);
    const cv::Rect inner(th, th, tile.width, tile.height);
    for (int r = inner.y; r < inner.y + inner.height; ++r) {
      for (int c = inner.x; c < inner.x + inner.width; ++c) {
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
    const cv::Mat cls = Traversability(spec_, bands[kElevation], inner);
    result.navigable += cv::countNonZero(cls == 1.f);
    result.obstacle += cv::countNonZero(cls == 2.f);
    classes.Write(tile.x, tile.y, {cls});
  });
  if (!sigmas.empty()) {
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    result.median_sigma_m = sigmas[sigmas.size() / 2];
  }
  if (result.cells == 0) result.min_elevation_m = result.max_elevation_m = NAN;
  classes.Flush();
  classes.SaveCog(traversability_path.string());
  WriteHillshadeCog(dem_path.string(), hillshade_path.string());
  cv::Mat shade = ReadRasterOverview(hillshade_path.string(), 1, spec_.preview_px);
  shade.setTo(NAN, shade == 0.f);
  const cv::Mat elevation = ReadRasterOverview(dem_path.string(), 1, spec_.preview_px);
  if (shade.size() != elevation.size()) cv::resize(shade, shade, elevation.size());
  WritePreview(elevation, shade, preview_path);
  return result;
}

}  // namespace seamap::dem
