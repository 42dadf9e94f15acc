#include "seamap/ortho/ortho.h"

#include <algorithm>
#include <cmath>
#include <list>
#include <map>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/image.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/camera_views.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"

namespace seamap {

const OptionTable& OrthoOptions::Table() {
  static const OptionTable table = OptionTable("ortho", "the orthomosaic (after dem)", {
      {"oversample", &OrthoOptions::oversample, "", Range::Closed(1, 8), 3,
       "output cells per DEM cell along each axis (3: the ground sampling distance, the DEM cell being 3 of them by "
       "default)"},
      {"views", &OrthoOptions::views, "", Range::Closed(1, 16), 3, "images blended per cell, the best first"},
      {"nadir_power", &OrthoOptions::nadir_power, "", Range::AtLeast(0), 8,
       "view weight: cos(off-nadir angle) to this power, times the image's sharpness (Laplacian), 1/range^2 and the "
       "border feathering"},
      {"feather", &OrthoOptions::feather, "", Range::OpenClosed(0, 0.5), 0.15,
       "weights ramp up from 0 at the image border over this fraction of its size, so that seams blend"},
      {"colour_correction", &OrthoOptions::colour_correction, "", Choices{"none", "attenuation"}, "none",
       "underwater colour correction: none, or attenuation (each channel times exp(beta_c * (range - median "
       "range)), beta_c fitted to log intensity against range over the survey's samples: light lost over the water "
       "path)"},
      {"tile_cells", &OrthoOptions::tile_cells, "cells", Range::Closed(64, 8192), 1024,
       "tile edge in output cells: memory is bounded by a tile and the image cache"},
      {"cache_images", &OrthoOptions::cache_images, "", Range::AtLeast(4), 128, "decoded images kept in memory"},
      {"preview_px", &OrthoOptions::preview_px, "px", Range::AtLeast(64), 2048, "longer side of the PNG preview"},
  });
  return table;
}

OrthoOptions::OrthoOptions() { Table().SetDefaults(this); }
bool OrthoOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

struct View {
  Rigid3 left_from_world;
  Eigen::Vector3d centre;      // NED
  Eigen::Vector2d centre_utm;  // easting, northing
  std::string path;
};

// Decoded left images with their sharpness, least recently used dropped.
class ImageCache {
 public:
  ImageCache(const std::vector<View>& views, int capacity) : views_(views), capacity_(capacity) {}
  struct Entry {
    cv::Mat image;
    double sharpness = 1;  // the grey image's Laplacian variance
    std::list<int>::iterator position;  // in order_
  };
  const Entry& Get(int k) {
    auto it = entries_.find(k);
    if (it != entries_.end()) {
      // Most recently used first, in O(1): every cell asks for several views.
      order_.splice(order_.begin(), order_, it->second.position);
      return it->second;
    }
    Entry e;
    e.image = cv::imread(views_[k].path, cv::IMREAD_COLOR);
    if (e.image.empty()) throw IoError(views_[k].path, "cannot read the image");
    cv::Mat grey, lap;
    cv::cvtColor(e.image, grey, cv::COLOR_BGR2GRAY);
    cv::Laplacian(grey, lap, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(lap, mean, sd);
    e.sharpness = std::max(1e-3, sd[0] * sd[0]);
    if (static_cast<int>(entries_.size()) >= capacity_) {
      entries_.erase(order_.back());
      order_.pop_back();
    }
    order_.push_front(k);
    e.position = order_.begin();
    return entries_.emplace(k, std::move(e)).first->second;
  }

 private:
  const std::vector<View>& views_;
  int capacity_;
  std::map<int, Entry> entries_;
  std::list<int> order_;
};

struct Sample {
  cv::Vec3f bgr;
  double weight, range;
};

// The lowest elevation of a DEM overview (1e30 where it has none): it bounds
// how far a camera sees.
double LowestElevation(const cv::Mat& coarse) {
  double min_elevation = 1e30;
  for (int r = 0; r < coarse.rows; ++r)
    for (int c = 0; c < coarse.cols; ++c)
      if (!std::isnan(coarse.at<float>(r, c))) min_elevation = std::min(min_elevation, double(coarse.at<float>(r, c)));
  return min_elevation;
}

// The left cameras as views, their centres in NED and UTM, and `reach`: how
// far from its centre (m, horizontally) a view sees a seafloor no lower than
// `min_elevation`, at most over the views.
std::vector<View> ViewsOf(const std::vector<CameraView>& cameras, const PinholeCamera& cam, const LocalNedFrame& frame,
                          const UtmZone& utm, double min_elevation, double* reach) {
  std::vector<View> views;
  *reach = 0;
  const double half_diagonal = 0.5 * std::hypot(cam.width, cam.height) / cam.fx;
  for (const CameraView& v : cameras) {
    const GeodeticPoint g = frame.ToGeodetic(v.centre);
    const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, utm);
    views.push_back({v.camera_from_world, v.centre, en, v.image});
    *reach = std::max(*reach, 1.5 * (g.height_m - min_elevation) * half_diagonal);
  }
  return views;
}

// The views' samples of world points: which views may see a UTM rectangle,
// and the colour and weight that each view gives a point (its images decoded
// through a cache).
class ViewSampler {
 public:
  ViewSampler(const OrthoOptions& o, const PinholeCamera& cam, const std::vector<View>& views, double reach,
              const LocalNedFrame& frame, const UtmZone& utm)
      : o_(o),
        cam_(cam),
        views_(views),
        reach_(reach),
        frame_(frame),
        utm_(utm),
        cache_(views, o.cache_images),
        feather_px_(o.feather * std::min(cam.width, cam.height)) {}

  // UTM (x, y, h) -> local NED (made affine over a tile, as in seamap dense).
  Eigen::Vector3d ToNed(const Eigen::Vector3d& utm) const {
    const Eigen::Vector2d ll = UtmToGeodetic(utm.head<2>(), utm_);
    return frame_.ToNed({ll.x(), ll.y(), utm.z()});
  }

  // Every candidate view's sample of a world point (NED), best weight first.
  void SamplesOf(const Eigen::Vector3d& ned, const std::vector<int>& candidates, std::vector<Sample>* out_s) {
    out_s->clear();
    for (int k : candidates) {
      const Eigen::Vector3d pc = views_[k].left_from_world * ned;
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d px = cam_.Project(pc);
      const double border =
          std::min({px.x() + 0.5, px.y() + 0.5, cam_.width - 0.5 - px.x(), cam_.height - 0.5 - px.y()});
      if (border < 1) continue;
      const Eigen::Vector3d ray = ned - views_[k].centre;
      const double cos_nadir = std::max(1e-3, ray.z() / ray.norm());
      const ImageCache::Entry& e = cache_.Get(k);
      // Nearer views resolve more: weight by the inverse square of the range too.
      const double w = std::min(1.0, border / feather_px_) * std::pow(cos_nadir, o_.nadir_power) *
                       std::sqrt(e.sharpness) / ray.squaredNorm();
      out_s->push_back({BilinearBgr(e.image, px.x(), px.y()), w, ray.norm()});
    }
    std::sort(out_s->begin(), out_s->end(), [](const Sample& a, const Sample& b) { return a.weight > b.weight; });
  }

  // The views within reach of the UTM rectangle [x0, x1] x [y0, y1].
  std::vector<int> CandidatesOf(double x0, double y0, double x1, double y1) const {
    std::vector<int> c;
    for (size_t k = 0; k < views_.size(); ++k) {
      const Eigen::Vector2d& p = views_[k].centre_utm;
      if (p.x() + reach_ >= x0 && p.x() - reach_ <= x1 && p.y() + reach_ >= y0 && p.y() - reach_ <= y1) {
        c.push_back(static_cast<int>(k));
      }
    }
    return c;
  }

  // Of `candidates`, those within reach of the square of `block` cells of
  // `cell` m whose top-left corner is (bx0, by1): into `out`.
  void BlockCandidates(const std::vector<int>& candidates, double bx0, double by1, int block, double cell,
                       std::vector<int>* out) const {
    out->clear();
    for (int k : candidates) {
      const Eigen::Vector2d& p = views_[k].centre_utm;
      if (p.x() + reach_ >= bx0 && p.x() - reach_ <= bx0 + block * cell && p.y() + reach_ >= by1 - block * cell &&
          p.y() - reach_ <= by1) {
        out->push_back(k);
      }
    }
  }

 private:
  const OrthoOptions& o_;
  const PinholeCamera& cam_;
  const std::vector<View>& views_;
  double reach_;
  const LocalNedFrame& frame_;
  const UtmZone& utm_;
  ImageCache cache_;
  double feather_px_;
};

// The underwater colour correction: each channel times
// exp(beta_c * (range - median_range)).
struct Attenuation {
  cv::Vec3d beta = cv::Vec3d(0, 0, 0);
  double median_range = 0;
};

// Attenuation: log(intensity_c) against range over a sparse sample of cells
// (every other cell of the DEM overview `coarse`); no correction (beta 0)
// with too few samples. Logs the fit.
Attenuation FitAttenuation(ViewSampler& sampler, const cv::Mat& coarse, const GeoRaster& dem_header,
                           const cv::Size& dem_size) {
  Attenuation fitted;
  std::vector<double> ranges;
  Eigen::Matrix<double, 2, 2> ata = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, 2, 3> atb = Eigen::Matrix<double, 2, 3>::Zero();
  const double sx = dem_size.width / static_cast<double>(coarse.cols),
               sy = dem_size.height / static_cast<double>(coarse.rows);
  std::vector<Sample> s;
  for (int r = 0; r < coarse.rows; r += 2) {
    for (int c = 0; c < coarse.cols; c += 2) {
      const float h = coarse.at<float>(r, c);
      if (std::isnan(h)) continue;
      const double x = dem_header.x0 + (c + 0.5) * sx * dem_header.cell_size_m;
      const double y = dem_header.y0 - (r + 0.5) * sy * dem_header.cell_size_m;
      sampler.SamplesOf(sampler.ToNed({x, y, h}), sampler.CandidatesOf(x, y, x, y), &s);
      for (const Sample& v : s) {
        if (std::min({v.bgr[0], v.bgr[1], v.bgr[2]}) < 1) continue;
        const Eigen::Vector2d a(1.0, v.range);
        ata += a * a.transpose();
        for (int ch = 0; ch < 3; ++ch) atb.col(ch) += a * std::log(v.bgr[ch]);
        ranges.push_back(v.range);
      }
    }
  }
  if (ranges.size() > 100 && ata.determinant() > 1e-9) {
    const Eigen::Matrix<double, 2, 3> fit = ata.ldlt().solve(atb);
    for (int ch = 0; ch < 3; ++ch) fitted.beta[ch] = -fit(1, ch);  // log I = log J - beta r
    std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
    fitted.median_range = ranges[ranges.size() / 2];
  }
  spdlog::info("ortho: attenuation per metre of range (b, g, r) {:.3f} {:.3f} {:.3f} about {:.2f} m",
               fitted.beta[0], fitted.beta[1], fitted.beta[2], fitted.median_range);
  return fitted;
}

// What the tiles add up to: the cells with an elevation at the DEM's own
// resolution, the coloured cells, and the grey difference of the two best
// views at a sparse sample of the cells that two views see.
struct CellCounts {
  long dem_cells = 0, coloured = 0;
  std::vector<float> disagreement;
};

// UTM -> NED about a tile's centre (UTM, at the lowest elevation): affine,
// ned = n0 + jac * (utm - centre).
struct TileAffine {
  Eigen::Vector3d centre, n0;
  Eigen::Matrix3d jac;
};

// Colours the tiles of the output grid from the views, adding to `counts`.
class TileRenderer {
 public:
  TileRenderer(const OrthoOptions& o, const GeoRaster& grid, double min_elevation, ViewSampler& sampler,
               const Attenuation& attenuation, CellCounts* counts)
      : o_(o),
        grid_(grid),
        cell_(grid.cell_size_m),
        min_elevation_(min_elevation),
        sampler_(sampler),
        attenuation_(attenuation),
        counts_(counts) {}

  // The bands (red, green, blue, alpha; 0 where no view sees a cell) of
  // `tile` (output cells) over `dem`, the DEM window under it with one cell
  // of halo.
  std::vector<cv::Mat> Render(const cv::Rect& tile, const GeoRaster& dem) {
    const int c0 = tile.x, r0 = tile.y;
    const double tx0 = grid_.x0 + c0 * cell_, ty1 = grid_.y0 - r0 * cell_;
    const double tx1 = tx0 + tile.width * cell_, ty0 = ty1 - tile.height * cell_;
    const std::vector<int> candidates = sampler_.CandidatesOf(tx0, ty0, tx1, ty1);
    std::vector<cv::Mat> bands(4);
    for (cv::Mat& b : bands) b = cv::Mat(tile.height, tile.width, CV_32F, cv::Scalar(0));
    if (candidates.empty()) return bands;
    TileAffine affine;
    affine.centre = Eigen::Vector3d(0.5 * (tx0 + tx1), 0.5 * (ty0 + ty1), min_elevation_);
    affine.n0 = sampler_.ToNed(affine.centre);
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d step = Eigen::Vector3d::Unit(a);
      affine.jac.col(a) = (sampler_.ToNed(affine.centre + step) - sampler_.ToNed(affine.centre - step)) / 2.0;
    }
    // Candidates per block of kBlock x kBlock cells (a tile's list is long).
    std::vector<int> block_candidates;
    for (int r = 0; r < tile.height; ++r) {
      for (int c = 0; c < tile.width; ++c) {
        if (c % kBlock == 0) {
          const double bx0 = grid_.x0 + (c0 + c) * cell_, by1 = grid_.y0 - (r0 + r - r % kBlock) * cell_;
          sampler_.BlockCandidates(candidates, bx0, by1, kBlock, cell_, &block_candidates);
        }
        ColourCell(tile, r, c, dem, affine, block_candidates, &bands);
      }
    }
    return bands;
  }

 private:
  static constexpr int kBlock = 32;

  // The DEM at the output cell (r, c) of a tile, centred at (x, y): its own
  // cell without oversampling, else bilinear (the nearest DEM cell where
  // bilinear has no value); NaN where the DEM has none.
  double Elevation(const GeoRaster& dem, int r, int c, double x, double y) const {
    if (o_.oversample == 1) return dem.bands[0].at<float>(r + 1, c + 1);
    const double h = dem.Sample(0, x, y);
    if (!std::isnan(h)) return h;
    const int dc = static_cast<int>(std::floor((x - dem.x0) / dem.cell_size_m)),
              dr = static_cast<int>(std::floor((dem.y0 - y) / dem.cell_size_m));
    return dem.bands[0].at<float>(std::clamp(dr, 0, dem.Height() - 1), std::clamp(dc, 0, dem.Width() - 1));
  }

  // Colours cell (r, c) of `tile` into `bands`: the weighted mean of the
  // `options.views` best samples among `candidates`, attenuation-corrected.
  void ColourCell(const cv::Rect& tile, int r, int c, const GeoRaster& dem, const TileAffine& affine,
                  const std::vector<int>& candidates, std::vector<cv::Mat>* bands) {
    const int c0 = tile.x, r0 = tile.y;
    const double x = grid_.CellX(c0 + c), y = grid_.CellY(r0 + r);
    const double h = Elevation(dem, r, c, x, y);
    if (std::isnan(h)) return;
    if ((r0 + r) % o_.oversample == 0 && (c0 + c) % o_.oversample == 0) ++counts_->dem_cells;
    const Eigen::Vector3d ned = affine.n0 + affine.jac * (Eigen::Vector3d(x, y, h) - affine.centre);
    std::vector<Sample>& s = samples_;
    sampler_.SamplesOf(ned, candidates, &s);
    if (s.empty()) return;
    if (s.size() >= 2 && ((r0 + r) * 7 + c0 + c) % 5 == 0) {
      const float g0 = 0.114f * s[0].bgr[0] + 0.587f * s[0].bgr[1] + 0.299f * s[0].bgr[2];
      const float g1 = 0.114f * s[1].bgr[0] + 0.587f * s[1].bgr[1] + 0.299f * s[1].bgr[2];
      counts_->disagreement.push_back(std::abs(g0 - g1));
    }
    const cv::Vec3d& beta = attenuation_.beta;
    const double median_range = attenuation_.median_range;
    cv::Vec3d sum(0, 0, 0);
    double sw = 0;
    for (size_t v = 0; v < std::min(s.size(), static_cast<size_t>(o_.views)); ++v) {
      for (int ch = 0; ch < 3; ++ch) {
        sum[ch] += s[v].weight * s[v].bgr[ch] * std::exp(beta[ch] * (s[v].range - median_range));
      }
      sw += s[v].weight;
    }
    (*bands)[0].at<float>(r, c) = static_cast<float>(std::clamp(sum[2] / sw, 0.0, 255.0));
    (*bands)[1].at<float>(r, c) = static_cast<float>(std::clamp(sum[1] / sw, 0.0, 255.0));
    (*bands)[2].at<float>(r, c) = static_cast<float>(std::clamp(sum[0] / sw, 0.0, 255.0));
    (*bands)[3].at<float>(r, c) = 255;
    ++counts_->coloured;
  }

  const OrthoOptions& o_;
  const GeoRaster& grid_;
  double cell_;
  double min_elevation_;
  ViewSampler& sampler_;
  Attenuation attenuation_;
  CellCounts* counts_;
  std::vector<Sample> samples_;  // a cell's, reused
};

// The preview: the COG's bands resampled (longer side `preview_px`), alpha
// as transparency.
void WritePreview(const ProductFiles& products, int preview_px) {
  std::vector<cv::Mat> channels;
  for (int b : {3, 2, 1, 4}) {
    cv::Mat m = ReadRasterOverview(products.Ortho().string(), b, preview_px), m8;
    m.convertTo(m8, CV_8U);
    channels.push_back(m8);
  }
  cv::Mat preview;
  cv::merge(channels, preview);
  WritePngAtomic(products.OrthoPreview(), preview);
}

}  // namespace

OrthoSummary RunOrtho(const OrthoOptions& o, const Workspace& workspace) {
  const Timer timer = StartStage("ortho", o);
  const IngestFiles ingest = workspace.Ingest();
  const ProductFiles products = workspace.Products();
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!info.georeferenced) {
    throw InputError(ingest.MissionInfo().string(), 0, "the survey is not georeferenced: an orthomosaic needs its CRS");
  }
  if (!fs::exists(products.Dem())) throw IoError(products.Dem().string(), "missing: run seamap dem first");
  cv::Size dem_size;
  const GeoRaster dem_header = ReadGeoTiffHeader(products.Dem().string(), &dem_size);
  if (dem_header.epsg != info.utm.Epsg()) {
    throw InputError(products.Dem().string(), 0,
                     fmt::format("EPSG {} differs from the mission's {}", dem_header.epsg, info.utm.Epsg()));
  }
  PinholeCamera cam;
  const std::vector<CameraView> cameras = ReadLeftCameraViews(workspace, &cam);
  const LocalNedFrame frame(info.origin);

  const cv::Mat coarse = ReadRasterOverview(products.Dem().string(), 1, 256);
  const double min_elevation = LowestElevation(coarse);
  double reach = 0;
  const std::vector<View> views = ViewsOf(cameras, cam, frame, info.utm, min_elevation, &reach);

  const double cell = dem_header.cell_size_m / o.oversample;
  const int width = dem_size.width * o.oversample, height = dem_size.height * o.oversample;
  GeoRaster grid = dem_header;
  grid.cell_size_m = cell;
  grid.band_names = {"red", "green", "blue", "alpha"};
  workspace.CreateDirectories();
  fs::create_directories(workspace.Ortho().dir);
  GeoTiffScratch out((workspace.Ortho().dir / ".ortho.tmp.tif").string(), grid, width, height, true);
  ViewSampler sampler(o, cam, views, reach, frame, info.utm);

  Attenuation attenuation;
  if (o.colour_correction == "attenuation") attenuation = FitAttenuation(sampler, coarse, dem_header, dem_size);

  OrthoSummary summary;
  summary.width = width;
  summary.height = height;
  CellCounts counts;
  TileRenderer renderer(o, grid, min_elevation, sampler, attenuation, &counts);
  const int t = o.tile_cells;
  Progress progress("ortho tiles", static_cast<int64_t>((width + t - 1) / t) * ((height + t - 1) / t));
  for (int r0 = 0; r0 < height; r0 += t) {
    for (int c0 = 0; c0 < width; c0 += t) {
      progress.Tick();
      const cv::Rect tile(c0, r0, std::min(t, width - c0), std::min(t, height - r0));
      // The DEM window under the tile, one cell of halo for interpolation.
      const cv::Rect dem_window(c0 / o.oversample - 1, r0 / o.oversample - 1, tile.width / o.oversample + 3,
                                tile.height / o.oversample + 3);
      const GeoRaster dem = ReadGeoTiffWindow(products.Dem().string(), dem_window);
      // (GDAL rounds to the byte bands.)
      out.Write(tile.x, tile.y, renderer.Render(tile, dem));
    }
  }
  progress.Finish();
  out.Flush();
  out.SaveCog(products.Ortho().string());
  WritePreview(products, o.preview_px);

  summary.cells = counts.coloured;
  summary.coverage =
      counts.dem_cells ? static_cast<double>(summary.cells) / (counts.dem_cells * o.oversample * o.oversample) : 0.0;
  std::vector<float>& disagreement = counts.disagreement;
  if (!disagreement.empty()) {
    std::nth_element(disagreement.begin(), disagreement.begin() + disagreement.size() / 2, disagreement.end());
    summary.view_disagreement = disagreement[disagreement.size() / 2];
  }
  summary.wall_time_s = timer.ElapsedSeconds();
  StageManifest manifest("ortho", workspace.OrthoInputs(), workspace.OrthoOutputs(), OrthoOptions::Table().Values(o));
  manifest.summary = {{"width", width},
                      {"height", height},
                      {"cell_size_m", cell},
                      {"epsg", grid.epsg},
                      {"cells", summary.cells},
                      {"coverage", summary.coverage},
                      {"view_disagreement_grey", summary.view_disagreement},
                      {"attenuation_per_m_bgr", {attenuation.beta[0], attenuation.beta[1], attenuation.beta[2]}},
                      {"attenuation_median_range_m", attenuation.median_range}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, workspace.Ortho().Manifest());
  spdlog::info("ortho: {}x{} cells of {:.3f} m, {} coloured ({:.1f} % of the DEM's), two best views differ by {:.1f} "
               "grey levels (median); {:.1f} s",
               width, height, cell, summary.cells, 100 * summary.coverage, summary.view_disagreement,
               summary.wall_time_s);
  return summary;
}

}  // namespace seamap
