#include "seamap/mesh/mesh.h"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <set>
#include <vector>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/image.h"
#include "seamap/core/parallel.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/camera_views.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"
#include "decimate.h"
#include "patch_file.h"
#include "points_surface.h"
#include "lod.h"
#include "ply_stream.h"
#include "texture.h"

namespace seamap {

const OptionTable& MeshOptions::Table() {
  static const OptionTable table = OptionTable(
      "mesh", "the terrain mesh (after dem and ortho): PLY, textured OBJ, preview", {
      {"surface", &MeshOptions::surface, "", Choices{"dem", "points"}, "dem",
       "dem (the DEM's grid mesh, decimated: a height field) or points (PCL's Poisson reconstruction of the dense "
       "clouds, tile by tile, trimmed to where points are: full 3-D, for overhangs and steep structure)"},
      {"points_voxel_m", &MeshOptions::points_voxel_m, "m", Range::AtLeast(0), 0,
       "surface points: the clouds thinned to one point per voxel (0: the DEM's cell)"},
      {"points_trim_m", &MeshOptions::points_trim_m, "m", Range::AtLeast(0), 0,
       "surface points: faces with a corner farther than this from every point are dropped (0: twice the voxel)"},
      {"poisson_depth", &MeshOptions::poisson_depth, "", Range::Closed(5, 14).OrZero("from the voxel and the tile"), 0,
       "surface points: Poisson octree depth"},
      {"max_error_m", &MeshOptions::max_error_m, "m", Range::AtLeast(0), 0,
       "decimation bound: distance of any full-resolution vertex from the mesh (0: max_error_sigma times the DEM's "
       "median sigma)"},
      {"max_error_sigma", &MeshOptions::max_error_sigma, "", Range::Above(0), 1.5,
       "the bound in DEM median sigmas when max_error_m is 0 (small survey: 1 -> 6.1x fewer faces than the grid, "
       "mesh RMS 8.3 mm; 1.5 -> 10.2x, 9.1 mm; 2 -> 15.1x, 9.8 mm)"},
      {"max_normal_change_deg", &MeshOptions::max_normal_change_deg, "deg", Range::OpenClosed(0, 180), 60,
       "a collapse may turn a face's normal by at most this"},
      {"tile_cells", &MeshOptions::tile_cells, "cells", Range::Closed(16, 8192), 512,
       "build tile edge in DEM cells, rounded up to lod_tile_cells times a power of two: the grid (or the points' "
       "Poisson surface) is built and decimated a tile at a time, one workflow job each (seamap run); memory is "
       "bounded by four such tiles"},
      {"threads", &MeshOptions::threads, "", Range::AtLeast(0), 0,
       "tiles decimated and views textured in parallel (0: all cores; the mesh is the same)"},
      {"texel_scale", &MeshOptions::texel_scale, "", Range::OpenClosed(0, 1), 1,
       "texels per image pixel at most; smaller when a tile's charts would not fit its atlas"},
      {"atlas_max_px", &MeshOptions::atlas_max_px, "px", Range::Closed(256, 16384), 4096,
       "longest side of a tile's texture atlas: each face from its best unoccluded view, charts packed into one "
       "atlas per tile of the finest level of detail (small survey: 2048 x 1084 at most, at 1 texel per pixel)"},
      {"view_smoothness", &MeshOptions::view_smoothness, "", Range::AtLeast(0), 1,
       "label smoothing: cost of a neighbour textured from another view, against -log(score ratio): fewer, larger "
       "charts (0: every face its best view, more charts)"},
      {"level_seams", &MeshOptions::level_seams, "", Range(), true,
       "level colours at chart seams: a gain per chart, then per-vertex blending"},
      {"colour_correction", &MeshOptions::colour_correction, "", Choices{"ortho", "none"}, "ortho",
       "ortho (the orthomosaic's fitted underwater attenuation, from work/ortho/manifest.json) or none"},
      {"preview_px", &MeshOptions::preview_px, "px", Range::Closed(64, 8192), 1600,
       "width of the rendered preview PNG"},
      {"lod_tile_cells", &MeshOptions::lod_tile_cells, "cells", Range::Closed(16, 8192), 256,
       "levels of detail (products/tiles/): the finest level's tile edge in DEM cells, also the texture's tile; "
       "each coarser level doubles it and the geometric error"},
  });
  return table;
}

MeshOptions::MeshOptions() { Table().SetDefaults(this); }
bool MeshOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

// The DEM's median sigma, from its overview.
double MedianSigma(const std::string& dem) {
  const cv::Mat s = ReadRasterOverview(dem, 2, 1024);
  std::vector<float> v;
  for (int r = 0; r < s.rows; ++r)
    for (int c = 0; c < s.cols; ++c)
      if (std::isfinite(s.at<float>(r, c)) && s.at<float>(r, c) > 0) v.push_back(s.at<float>(r, c));
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// One tile's grid mesh over `window` (DEM cells; vertices at their centres),
// decimated; vertices on the window's two outer rows and columns and on the
// data's boundary are kept. `cell` receives each vertex's DEM cell index (row * width + col).
struct TileMesh {
  Mesh mesh;
  OpenMesh::VPropHandleT<long> cell;
  long full_faces = 0;
};

void BuildTile(const GeoRaster& win, const cv::Rect& window, int raster_width, const Eigen::Vector2d& offset,
               double tolerance, double max_normal_change_deg, TileMesh* t) {
  Mesh& mesh = t->mesh;
  mesh.add_property(t->cell);
  const cv::Mat& z = win.bands[0];
  std::vector<Mesh::VertexHandle> grid(static_cast<size_t>(window.area()));
  for (int r = 0; r < window.height; ++r) {
    for (int c = 0; c < window.width; ++c) {
      const float h = z.at<float>(r, c);
      if (std::isnan(h)) continue;
      const double x = win.CellX(c) - offset.x(), y = win.CellY(r) - offset.y();
      const auto v = mesh.add_vertex(Mesh::Point(static_cast<float>(x), static_cast<float>(y), h));
      mesh.property(t->cell, v) = static_cast<long>(window.y + r) * raster_width + window.x + c;
      grid[static_cast<size_t>(r) * window.width + c] = v;
    }
  }
  auto at = [&](int c, int r) { return grid[static_cast<size_t>(r) * window.width + c]; };
  // Two triangles per square, counter-clockwise seen from above (x east, y
  // north, rows southwards), split along the same diagonal everywhere.
  for (int r = 0; r + 1 < window.height; ++r) {
    for (int c = 0; c + 1 < window.width; ++c) {
      const Mesh::VertexHandle v00 = at(c, r), v01 = at(c + 1, r), v10 = at(c, r + 1), v11 = at(c + 1, r + 1);
      // (A face OpenMesh refuses, at a vertex where the data pinch, is left out.)
      if (v00.is_valid() && v10.is_valid() && v01.is_valid() && mesh.add_face(v00, v10, v01).is_valid()) {
        ++t->full_faces;
      }
      if (v01.is_valid() && v10.is_valid() && v11.is_valid() && mesh.add_face(v01, v10, v11).is_valid()) {
        ++t->full_faces;
      }
    }
  }
  mesh.request_vertex_status();
  for (int r = 0; r < window.height; ++r) {
    for (int c = 0; c < window.width; ++c) {
      const Mesh::VertexHandle v = at(c, r);
      if (!v.is_valid()) continue;
      // The border and the next row in: the faces between them stay the
      // grid's, so that no decimated face reaches along the border (where it
      // could overlap the neighbouring tile's across a gap in the data).
      const bool border = r <= 1 || c <= 1 || r + 2 >= window.height || c + 2 >= window.width;
      if (border || mesh.is_boundary(v) || mesh.is_isolated(v)) mesh.status(v).set_locked(true);
    }
  }
  mesh::Decimate(&mesh, tolerance, max_normal_change_deg, /*height_field_only=*/true);
  mesh.garbage_collection();
}

// The DEM's grid mesh over build tile (bi, bj), a square of `cells` DEM
// cells (plus the next tile's first row and column, which the tiles share),
// decimated; vertex colours from the orthomosaic when there is one (`ortho`
// empty: grey).
mesh::SurfacePatch GridPatch(const std::string& dem, const std::string& ortho, const cv::Size& size, int cells,
                             const Eigen::Vector2d& offset, double tolerance, double max_normal_change_deg, int bi,
                             int bj) {
  const cv::Rect window = cv::Rect(bi * cells, bj * cells, cells + 1, cells + 1) & cv::Rect(0, 0, size.width, size.height);
  const GeoRaster win = ReadGeoTiffWindow(dem, window);
  TileMesh tile;
  BuildTile(win, window, size.width, offset, tolerance, max_normal_change_deg, &tile);
  mesh::SurfacePatch patch;
  patch.full_faces = tile.full_faces;
  if (tile.mesh.n_faces() == 0) return patch;
  // How many build tiles hold a vertex line (tiles share their edges).
  const int last_x = (size.width - 2) / cells, last_y = (size.height - 2) / cells;  // (the last tiles' indices)
  auto holders = [&](int cell, int last) { return (cell % cells == 0 && cell > 0 && cell / cells <= last) ? 2 : 1; };
  std::vector<int> index(tile.mesh.n_vertices(), -1);
  for (const Mesh::VertexHandle v : tile.mesh.vertices()) {
    if (tile.mesh.is_isolated(v)) continue;
    const long cell = tile.mesh.property(tile.cell, v);
    const int col = static_cast<int>(cell % size.width), row = static_cast<int>(cell / size.width);
    const Mesh::Point& p = tile.mesh.point(v);
    index[v.idx()] = static_cast<int>(patch.xyz.size());
    patch.xyz.emplace_back(p[0], p[1], p[2]);
    patch.id.push_back(cell);
    patch.shared_by.push_back(static_cast<uint8_t>(holders(col, last_x) * holders(row, last_y)));
    patch.sigma.push_back(win.bands[1].at<float>(row - window.y, col - window.x));
  }
  for (const Mesh::FaceHandle f : tile.mesh.faces()) {
    std::array<int, 3> c{};
    int j = 0;
    for (const Mesh::VertexHandle v : tile.mesh.fv_range(f)) c[j++] = index[v.idx()];
    patch.faces.push_back(c);
  }
  // The vertices' colours: the orthomosaic's pixel under each, read in
  // strips of rows (the whole window, as floats, would be several times the
  // tile's mesh).
  patch.rgb.assign(patch.xyz.size(), {128, 128, 128});
  if (!ortho.empty()) {
    cv::Size ortho_size;
    const GeoRaster oh = ReadGeoTiffHeader(ortho, &ortho_size);
    std::vector<cv::Point> px(patch.xyz.size());
    int row0 = INT_MAX, row1 = INT_MIN, col0 = INT_MAX, col1 = INT_MIN;
    for (size_t v = 0; v < px.size(); ++v) {
      px[v] = cv::Point(static_cast<int>(std::floor((patch.xyz[v].x() + offset.x() - oh.x0) / oh.cell_size_m)),
                        static_cast<int>(std::floor((oh.y0 - (patch.xyz[v].y() + offset.y())) / oh.cell_size_m)));
      row0 = std::min(row0, px[v].y), row1 = std::max(row1, px[v].y);
      col0 = std::min(col0, px[v].x), col1 = std::max(col1, px[v].x);
    }
    constexpr int kStrip = 128;
    for (int start = row0; start <= row1; start += kStrip) {
      const cv::Rect rect = cv::Rect(col0, start, col1 - col0 + 1, kStrip) & cv::Rect(0, 0, ortho_size.width, ortho_size.height);
      if (rect.empty()) continue;
      const GeoRaster strip = ReadGeoTiffWindow(ortho, rect);
      for (size_t v = 0; v < px.size(); ++v) {
        if (!rect.contains(px[v])) continue;
        const int c = px[v].x - rect.x, r = px[v].y - rect.y;
        if (strip.bands[3].at<float>(r, c) > 0) {
          for (int ch = 0; ch < 3; ++ch) patch.rgb[v][ch] = cv::saturate_cast<uint8_t>(strip.bands[ch].at<float>(r, c));
        }
      }
    }
  }
  return patch;
}

// The box the mesh lies in (products' frame), from the DEM's overview: the
// preview is framed by it before any tile is drawn.
void DemBox(const std::string& dem, const GeoRaster& header, const cv::Size& size, const Eigen::Vector2d& offset,
            Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  const cv::Mat z = ReadRasterOverview(dem, 1, 1024);
  const double sx = double(size.width) / z.cols, sy = double(size.height) / z.rows;
  *lo = Eigen::Vector3d::Constant(1e300), *hi = -*lo;
  for (int r = 0; r < z.rows; ++r) {
    for (int c = 0; c < z.cols; ++c) {
      const float h = z.at<float>(r, c);
      if (!std::isfinite(h)) continue;
      for (int corner = 0; corner < 4; ++corner) {
        const Eigen::Vector3d p(header.x0 + (c + corner % 2) * sx * header.cell_size_m - offset.x(),
                                header.y0 - (r + corner / 2) * sy * header.cell_size_m - offset.y(), h);
        *lo = lo->cwiseMin(p), *hi = hi->cwiseMax(p);
      }
    }
  }
}

}  // namespace

namespace {

// What every step of the stage reads first: the DEM's grid, the bound, the
// frame, and the build tiles.
struct Context {
  MissionInfo info;
  GeoRaster header;
  cv::Size size;
  double median_sigma = 0, tolerance = 0;
  Eigen::Vector2d offset;
  bool colour = false;
  int threads = 1;
  mesh::TileGrid grid;
  int build_cells = 0;
  std::vector<std::string> build_tiles;  // "<bi>_<bj>", in rows
};

Context ReadContext(const MeshOptions& o, const Workspace& workspace) {
  Context c;
  const IngestFiles ingest = workspace.Ingest();
  const ProductFiles products = workspace.Products();
  c.info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!c.info.georeferenced) {
    throw InputError(ingest.MissionInfo().string(), 0, "the survey is not georeferenced: a terrain mesh needs its CRS");
  }
  if (!fs::exists(products.Dem())) throw IoError(products.Dem().string(), "missing: run seamap dem first");
  c.header = ReadGeoTiffHeader(products.Dem().string(), &c.size);
  if (c.header.epsg != c.info.utm.Epsg()) {
    throw InputError(products.Dem().string(), 0,
                     fmt::format("EPSG {} differs from the mission's {}", c.header.epsg, c.info.utm.Epsg()));
  }
  c.median_sigma = MedianSigma(products.Dem().string());
  c.tolerance = o.max_error_m > 0 ? o.max_error_m : o.max_error_sigma * c.median_sigma;
  if (!(c.tolerance > 0)) {
    throw InputError(products.Dem().string(), 0,
                     "no elevation with a sigma: the DEM is empty (or set mesh.max_error_m for a DEM without sigma)");
  }
  // Vertices less a round offset (km), so that float32 keeps sub-millimetre.
  c.offset = Eigen::Vector2d(std::floor(c.header.x0 / 1000) * 1000,
                             std::floor((c.header.y0 - c.size.height * c.header.cell_size_m) / 1000) * 1000);
  c.colour = o.surface == "dem" && fs::exists(products.Ortho());
  c.threads = ThreadCount(o.threads);
  // The tiles: the finest level of detail's squares of lod_tile_cells from
  // the first DEM cell's centre (the grid's first vertex), built in squares
  // of tile_cells (or one square over the survey, when that is smaller).
  mesh::TileGrid& grid = c.grid;
  grid.origin = Eigen::Vector2d(c.header.x0 + 0.5 * c.header.cell_size_m - c.offset.x(),
                                c.header.y0 - 0.5 * c.header.cell_size_m - c.offset.y());
  grid.tile_m = o.lod_tile_cells * c.header.cell_size_m;
  grid.nx = std::max(1, (c.size.width - 1 + o.lod_tile_cells - 1) / o.lod_tile_cells);
  grid.ny = std::max(1, (c.size.height - 1 + o.lod_tile_cells - 1) / o.lod_tile_cells);
  while ((o.lod_tile_cells << grid.build_level) < o.tile_cells && grid.build_level < grid.TopLevel()) ++grid.build_level;
  c.build_cells = o.lod_tile_cells << grid.build_level;
  const int b = 1 << grid.build_level;
  for (int bj = 0; bj < (grid.ny + b - 1) / b; ++bj)
    for (int bi = 0; bi < (grid.nx + b - 1) / b; ++bi) c.build_tiles.push_back(fmt::format("{}_{}", bi, bj));
  return c;
}

mesh::PointSurfaceSettings PointSettings(const MeshOptions& o, const Context& c) {
  mesh::PointSurfaceSettings ps;
  ps.voxel_m = o.points_voxel_m > 0 ? o.points_voxel_m : c.header.cell_size_m;
  ps.trim_m = o.points_trim_m > 0 ? o.points_trim_m : 2 * ps.voxel_m;
  ps.depth = o.poisson_depth;
  ps.tolerance_m = c.tolerance;
  ps.max_normal_change_deg = o.max_normal_change_deg;
  ps.threads = c.threads;
  return ps;
}

// Each pair's left camera centre, in the mesh's frame (the points surface's normals face them).
std::vector<Eigen::Vector3d> PairCentres(const Workspace& workspace, const Context& c) {
  PinholeCamera camera;
  const LocalNedFrame frame(c.info.origin);
  std::vector<Eigen::Vector3d> centres;
  for (const CameraView& v : ReadLeftCameraViews(workspace, &camera)) {
    centres.push_back(NedToUtm(frame, c.info.utm, v.centre) - Eigen::Vector3d(c.offset.x(), c.offset.y(), 0));
  }
  return centres;
}

// Sorts the points into the build tiles' files in `dir`; returns the points read.
long SortPoints(const MeshOptions& o, const Workspace& workspace, const Context& c, const fs::path& dir) {
  const DenseChunks chunks = ReadDenseChunks(workspace, c.info.utm.Epsg());
  PinholeCamera camera;
  const int pairs = static_cast<int>(ReadLeftCameraViews(workspace, &camera).size());
  return mesh::SortPointsIntoTiles(chunks.clouds, chunks.cloud_infos, Eigen::Vector3d(c.offset.x(), c.offset.y(), 0),
                                   pairs, c.grid, PointSettings(o, c), dir);
}

// "<bi>_<bj>" -> (bi, bj), one of the context's build tiles; else an OptionError.
std::pair<int, int> BuildTileOf(const Context& c, const std::string& id) {
  int bi = 0, bj = 0, used = 0;
  if (std::find(c.build_tiles.begin(), c.build_tiles.end(), id) == c.build_tiles.end() ||
      std::sscanf(id.c_str(), "%d_%d%n", &bi, &bj, &used) != 2) {
    throw OptionError(fmt::format("--tile '{}': not a build tile of this DEM and mesh.tile_cells ({} tiles, 0_0 .. {})",
                                  id, c.build_tiles.size(), c.build_tiles.back()));
  }
  return {bi, bj};
}

constexpr const char* kPlanFormat = "seamap mesh plan";

// The plan's build tiles must be this context's (the same DEM and options).
void CheckPlan(const Workspace& workspace, const Context& c, long* points_read) {
  const fs::path path = workspace.Mesh().Plan();
  if (!fs::exists(path)) throw IoError(path.string(), "missing: run seamap mesh --plan first");
  const nlohmann::json j = ReadJsonFile(path);
  if (j.value("format", "") != kPlanFormat) throw FormatError(path.string(), "not a seamap mesh plan");
  if (j.value("build_tiles", nlohmann::json()) != nlohmann::json(c.build_tiles) ||
      j.value("build_cells", 0) != c.build_cells) {
    throw FormatError(path.string(), "made for another DEM or mesh.tile_cells: rerun seamap mesh --plan");
  }
  *points_read = j.value("points_read", 0L);
}

// The texture's settings: the options', and the orthomosaic's fitted
// attenuation with colour_correction ortho. Throws IoError for a missing
// ortho manifest, FormatError for one without the attenuation.
mesh::TextureSettings TextureSettingsOf(const MeshOptions& o, const Workspace& workspace, const Context& c) {
  mesh::TextureSettings ts;
  ts.texel_scale = o.texel_scale;
  ts.atlas_max_px = o.atlas_max_px;
  ts.smoothness = o.view_smoothness;
  ts.level_seams = o.level_seams;
  ts.threads = c.threads;
  if (o.colour_correction == "ortho") {
    const fs::path m = workspace.Ortho().Manifest();
    if (!fs::exists(m)) {
      throw IoError(m.string(), "missing: run seamap ortho first (or set mesh.colour_correction: none)");
    }
    const nlohmann::json j = nlohmann::json::parse(ReadTextFile(m));
    const nlohmann::json& summary_json = j.at("summary");
    if (!summary_json.contains("attenuation_per_m_bgr") || !summary_json.contains("attenuation_median_range_m")) {
      throw FormatError(m.string(), "expected summary.attenuation_per_m_bgr and attenuation_median_range_m");
    }
    for (int ch = 0; ch < 3; ++ch) ts.attenuation_bgr_per_m[ch] = summary_json["attenuation_per_m_bgr"][ch].get<double>();
    ts.attenuation_median_range_m = summary_json["attenuation_median_range_m"].get<double>();
  }
  return ts;
}

// The georeferencing every tile and the mesh's sidecar carry: the CRS, the
// offset and the axes.
nlohmann::json GeorefBase(const Context& c) {
  return {{"crs", fmt::format("EPSG:{}", c.header.epsg)},
          {"crs_name", "WGS 84 / UTM zone " + c.info.utm.Name()},
          {"crs_wkt", CrsWkt(c.header.epsg)},
          {"offset_m", {c.offset.x(), c.offset.y(), 0.0}},
          {"axes", "x easting, y northing, z ellipsoidal height (m, up; the seafloor below sea level is negative); add "
                   "offset_m for the CRS"}};
}

// The points surface's figures, in the log.
void LogPointSurface(const mesh::PointSurfaceStats& st, const mesh::PointSurfaceSettings& ps) {
  spdlog::info("mesh: surface from {} dense points ({} after thinning to {:.3f} m, in {} tiles with their margins): "
               "{} Poisson faces, {} trimmed (no point within {:.3f} m), {} in the tiles, {} after decimation",
               st.points_read, st.points_used, ps.voxel_m, st.tiles, st.poisson_faces, st.trimmed_faces, ps.trim_m,
               st.surface_faces, st.faces);
}

// The tile tree's figures into the summary (a tree with faces: an empty one
// has no index).
void AddLodResult(const mesh::LodResult& lods, MeshSummary* summary) {
  summary->vertices = lods.vertices;
  summary->faces = lods.faces;
  summary->full_faces = lods.full_faces;
  summary->tiles = lods.build_tiles;
  summary->textured_faces = lods.textured_faces;
  summary->charts = lods.charts;
  summary->atlases = static_cast<int>(lods.atlases.size());
  summary->atlas_width = lods.largest_atlas_width;
  summary->atlas_height = lods.largest_atlas_height;
  summary->texel_scale = lods.texel_scale;
  summary->seam_step_raw = lods.seam_step_raw;
  summary->seam_step_levelled = lods.seam_step_levelled;
  summary->tile_seam_vertices = lods.tile_seam_vertices;
  summary->tile_seam_step_raw = lods.tile_seam_step_raw;
  summary->tile_seam_step_levelled = lods.tile_seam_step_levelled;
  summary->tile_seam_step_raw_p90 = lods.tile_seam_step_raw_p90;
  summary->tile_seam_step_levelled_p90 = lods.tile_seam_step_levelled_p90;
  summary->lod_levels = static_cast<int>(lods.index["levels"].size());
  for (const auto& level : lods.index["levels"]) summary->lod_tiles += static_cast<int>(level["tiles"].size());
}

// The mesh's georeferencing sidecar: `georef_base` with the surface, its
// vertex properties, its figures and its texture.
nlohmann::json MeshGeoref(const nlohmann::json& georef_base, const MeshOptions& o, const ProductFiles& products,
                          const mesh::LodResult& lods, const MeshSummary& summary, double tolerance) {
  nlohmann::json georef = georef_base;
  georef["surface"] = o.surface;
  georef["vertex_properties"] =
      o.surface == "dem" ? "x y z (float32), red green blue (uint8: the orthomosaic's), sigma (float32: the DEM's 1-sigma, m)"
                         : "x y z (float32), red green blue (uint8: the nearest dense point's), sigma (float32: the "
                           "nearest dense point's 1-sigma, m)";
  georef["vertices"] = summary.vertices;
  georef["faces"] = summary.faces;
  georef["max_error_m"] = tolerance;
  georef["texture"] = {
      {"obj", products.MeshObj().filename().string()},
      {"atlases", fmt::format("{}/L{}/<i>_<j>.png: the finest level of detail's tile atlases, one material each",
                              products.Tiles().filename().string(), lods.index["levels"].back()["level"].get<int>())},
      {"materials", summary.atlases},
      {"largest_atlas_px", {summary.atlas_width, summary.atlas_height}},
      {"textured_faces", summary.textured_faces},
      {"untextured", "faces no view sees: all three corners on one grey texel (zero UV area)"}};
  georef["levels_of_detail"] = products.Tiles().filename().string() + "/index.json";
  return georef;
}

// The products but the PLY and the tiles, into `scratch` under their final
// names: the textured OBJ (its materials the finest tiles' atlases, in
// `tiles_dir`), the preview, the georeferencing sidecar and .prj.
void WriteScratchProducts(const MeshOptions& o, const ProductFiles& products, const Context& c,
                          const mesh::LodResult& lods, const MeshSummary& summary, const nlohmann::json& georef_base,
                          const mesh::PreviewRenderer& preview, const fs::path& tiles_dir, const fs::path& scratch) {
  std::vector<std::string> maps;
  std::vector<fs::path> tile_objs;
  for (const std::string& atlas : lods.atlases) {
    maps.push_back((products.Tiles().filename() / atlas).generic_string());
    tile_objs.push_back(fs::path(tiles_dir / atlas).replace_extension(".obj"));
  }
  mesh::JoinTileObjs(tile_objs, maps, scratch / products.MeshObj().filename());
  WritePngAtomic(scratch / products.MeshPreview().filename(), preview.Image());
  const nlohmann::json georef = MeshGeoref(georef_base, o, products, lods, summary, c.tolerance);
  WriteFileAtomic(scratch / products.MeshGeoref().filename(), georef.dump(2) + "\n");
  WriteFileAtomic(scratch / products.MeshPrj().filename(), EsriWkt(c.header.epsg) + "\n");
}

// The stage's manifest (work/mesh/manifest.json).
void WriteMeshManifest(const MeshOptions& o, const Workspace& workspace, const Context& c, const MeshSummary& summary,
                       double preview_exaggeration) {
  const Eigen::Vector2d& offset = c.offset;
  StageManifest manifest("mesh", workspace.MeshInputs(), workspace.MeshOutputs(), MeshOptions::Table().Values(o));
  manifest.summary = {{"surface", o.surface},             {"points_used", summary.points_used},
                      {"vertices", summary.vertices},   {"faces", summary.faces},
                      {"full_faces", summary.full_faces}, {"tiles", summary.tiles},
                      {"max_error_m", c.tolerance},       {"dem_median_sigma_m", c.median_sigma},
                      {"coloured", c.colour},             {"offset_m", {offset.x(), offset.y(), 0.0}},
                      {"textured_faces", summary.textured_faces},
                      {"textured_fraction", double(summary.textured_faces) / summary.faces},
                      {"charts", summary.charts},
                      {"atlases", summary.atlases},
                      {"largest_atlas_px", {summary.atlas_width, summary.atlas_height}},
                      {"texel_scale", summary.texel_scale},
                      {"seam_step_raw_grey", summary.seam_step_raw},
                      {"seam_step_levelled_grey", summary.seam_step_levelled},
                      {"tile_seam_vertices", summary.tile_seam_vertices},
                      {"tile_seam_step_raw_grey", summary.tile_seam_step_raw},
                      {"tile_seam_step_levelled_grey", summary.tile_seam_step_levelled},
                      {"tile_seam_step_raw_p90_grey", summary.tile_seam_step_raw_p90},
                      {"tile_seam_step_levelled_p90_grey", summary.tile_seam_step_levelled_p90},
                      {"preview_exaggeration", preview_exaggeration},
                      {"lod_levels", summary.lod_levels},
                      {"lod_tiles", summary.lod_tiles}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, workspace.Mesh().Manifest());
}

// The texture's and the mesh's figures, in the log.
void LogMeshSummary(const MeshSummary& summary, double tolerance) {
  spdlog::info("mesh: texture {:.2f} % of faces from {} charts in {} tile atlases (largest {}x{}, at least {:.2f} "
               "texels/px), seam step {:.1f} -> {:.1f} grey; across tile edges {:.1f} -> {:.1f} grey (90th percentile "
               "{:.1f} -> {:.1f}, {} vertices)",
               100.0 * summary.textured_faces / summary.faces, summary.charts, summary.atlases, summary.atlas_width,
               summary.atlas_height, summary.texel_scale, summary.seam_step_raw, summary.seam_step_levelled,
               summary.tile_seam_step_raw, summary.tile_seam_step_levelled, summary.tile_seam_step_raw_p90,
               summary.tile_seam_step_levelled_p90, summary.tile_seam_vertices);
  spdlog::info("mesh: {} faces ({:.1f}x fewer than the grid's {}), {} vertices, {} tiles, bound {:.4f} m; {:.0f} faces/s, "
               "{:.1f} s",
               summary.faces, double(summary.full_faces) / summary.faces, summary.full_faces, summary.vertices,
               summary.tiles, tolerance, summary.faces_per_s, summary.wall_time_s);
}

// The tile tree over `build`'s patches, then the products and the manifest.
MeshSummary WriteProducts(const MeshOptions& o, const Workspace& workspace, const Context& c,
                          const mesh::PatchBuilder& build, int build_threads,
                          const std::function<mesh::PointSurfaceStats()>& point_stats, const Timer& timer) {
  const ProductFiles products = workspace.Products();
  const MissionInfo& info = c.info;
  const Eigen::Vector2d& offset = c.offset;
  const double tolerance = c.tolerance;
  PinholeCamera camera;
  const std::vector<CameraView> views = ReadLeftCameraViews(workspace, &camera);
  const LocalNedFrame frame(info.origin);

  // The texture, from the views at their optimised poses, tile by tile with
  // the levels of detail: the finest tiles' atlases are the mesh's.
  const mesh::TextureSettings ts = TextureSettingsOf(o, workspace, c);
  const nlohmann::json georef_base = GeorefBase(c);
  workspace.CreateDirectories();
  fs::create_directories(workspace.Mesh().dir);
  // Scratch (never committed: removed on the way out): the PLY's parts,
  // then the products written before they are renamed into place.
  const StagingDir scratch(products.dir / ".mesh");
  mesh::PlyStream ply(products.Mesh(), scratch.path());
  mesh::LodSettings lod;
  lod.finest_error_m = tolerance;
  lod.max_normal_change_deg = o.max_normal_change_deg;
  lod.height_field = o.surface == "dem";
  lod.texture = ts;
  lod.threads = build_threads;
  Eigen::Vector3d lo, hi;
  DemBox(products.Dem().string(), c.header, c.size, offset, &lo, &hi);
  mesh::PreviewRenderer preview(lo, hi, o.preview_px);
  auto to_ned = [&](const Eigen::Vector3d& p) {
    return UtmToNed(frame, info.utm, p + Eigen::Vector3d(offset.x(), offset.y(), 0));
  };
  StagingDir tiles_dir(products.Tiles());
  MeshSummary summary;
  summary.max_error_m = tolerance;
  const mesh::LodResult lods =
      mesh::BuildTileTree(c.grid, build, to_ned, camera, views, lod, georef_base, tiles_dir.path(), &preview, &ply);
  if (o.surface == "points") {
    const mesh::PointSurfaceStats st = point_stats();
    summary.points_used = st.points_used;
    LogPointSurface(st, PointSettings(o, c));
    if (lods.faces == 0) throw InputError(workspace.Dense().dir.string(), 0, "the dense points make no surface to mesh");
  }
  if (lods.faces == 0) throw InputError(products.Dem().string(), 0, "no elevations to mesh: the DEM is empty");
  AddLodResult(lods, &summary);
  ply.Finish();

  // The products, written in the scratch folder and renamed into place once
  // all are written, after the tiles, with the PLY last.
  WriteScratchProducts(o, products, c, lods, summary, georef_base, preview, tiles_dir.path(), scratch.path());
  tiles_dir.Commit();
  for (const fs::path& file : {products.MeshMtl(), products.MeshObj(), products.MeshPreview(), products.MeshGeoref(),
                               products.MeshPrj()}) {
    fs::rename(scratch.path() / file.filename(), file);
  }
  ply.Commit();

  summary.wall_time_s = timer.ElapsedSeconds();
  summary.faces_per_s = summary.full_faces / std::max(1e-9, summary.wall_time_s);
  WriteMeshManifest(o, workspace, c, summary, preview.exaggeration());
  LogMeshSummary(summary, tolerance);
  return summary;
}

}  // namespace

MeshSummary RunMesh(const MeshOptions& o, const Workspace& workspace) {
  const Timer timer = StartStage("mesh", o);
  const Context c = ReadContext(o, workspace);
  if (o.surface == "dem") {
    const std::string dem = workspace.Products().Dem().string();
    const std::string ortho = c.colour ? workspace.Products().Ortho().string() : "";
    const mesh::PatchBuilder build = [&](int bi, int bj) {
      return GridPatch(dem, ortho, c.size, c.build_cells, c.offset, c.tolerance, o.max_normal_change_deg, bi, bj);
    };
    return WriteProducts(o, workspace, c, build, c.threads, nullptr, timer);
  }
  // The points' tile files, removed as they are read (and on the way out).
  workspace.CreateDirectories();
  fs::create_directories(workspace.Mesh().dir);
  const StagingDir buckets(workspace.Mesh().PointsDir());
  const long read = SortPoints(o, workspace, c, buckets.path());
  mesh::PointSurface points(PairCentres(workspace, c), c.grid, PointSettings(o, c), buckets.path(), true);
  const mesh::PatchBuilder build = [&](int bi, int bj) { return points.Patch(bi, bj); };
  return WriteProducts(o, workspace, c, build, c.threads, [&] {
    mesh::PointSurfaceStats st = points.stats();
    st.points_read = read;
    return st;
  }, timer);
}

std::vector<std::string> RunMeshPlan(const MeshOptions& o, const Workspace& workspace) {
  const Context c = ReadContext(o, workspace);
  fs::create_directories(workspace.Mesh().dir);
  // The points surface's tile files (an empty folder for the DEM's surface).
  StagingDir points(workspace.Mesh().PointsDir());
  const long read = o.surface == "points" ? SortPoints(o, workspace, c, points.path()) : 0;
  points.Commit();
  const nlohmann::json plan = {{"format", kPlanFormat},
                               {"surface", o.surface},
                               {"build_cells", c.build_cells},
                               {"build_level", c.grid.build_level},
                               {"finest_tiles", {c.grid.nx, c.grid.ny}},
                               {"build_tiles", c.build_tiles},
                               {"points_read", read}};
  WriteFileAtomic(workspace.Mesh().Plan(), plan.dump(1) + "\n");
  // An earlier plan's build tiles that this one has not, and what killed jobs left half-written.
  std::set<std::string> keep;
  for (const std::string& id : c.build_tiles) keep.insert(MeshFiles::TileName(id));
  RemoveEntriesBut(workspace.Mesh().TilesDir(), keep);
  spdlog::info("mesh: {} build tiles of {} DEM cells", c.build_tiles.size(), c.build_cells);
  return c.build_tiles;
}

void RunMeshTile(const MeshOptions& o, const Workspace& workspace, const std::string& tile) {
  const Context c = ReadContext(o, workspace);
  long read = 0;
  CheckPlan(workspace, c, &read);
  const auto [bi, bj] = BuildTileOf(c, tile);
  fs::create_directories(workspace.Mesh().TilesDir());
  if (o.surface == "dem") {
    const std::string ortho = c.colour ? workspace.Products().Ortho().string() : "";
    const mesh::SurfacePatch patch = GridPatch(workspace.Products().Dem().string(), ortho, c.size, c.build_cells,
                                               c.offset, c.tolerance, o.max_normal_change_deg, bi, bj);
    mesh::WritePatch(patch, {}, workspace.Mesh().Tile(tile));
    return;
  }
  mesh::PointSurface points(PairCentres(workspace, c), c.grid, PointSettings(o, c), workspace.Mesh().PointsDir(), false);
  const mesh::SurfacePatch patch = points.Patch(bi, bj);
  mesh::WritePatch(patch, points.stats(), workspace.Mesh().Tile(tile));
}

MeshSummary MergeMesh(const MeshOptions& o, const Workspace& workspace) {
  const Timer timer;
  const Context c = ReadContext(o, workspace);
  long read = 0;
  CheckPlan(workspace, c, &read);
  std::mutex mutex;
  mesh::PointSurfaceStats stats;
  stats.points_read = read;
  const mesh::PatchBuilder build = [&](int bi, int bj) {
    mesh::PointSurfaceStats st;
    mesh::SurfacePatch patch = mesh::ReadPatch(workspace.Mesh().Tile(fmt::format("{}_{}", bi, bj)), &st);
    const std::lock_guard<std::mutex> lock(mutex);
    stats.points_used += st.points_used, stats.poisson_faces += st.poisson_faces;
    stats.trimmed_faces += st.trimmed_faces, stats.surface_faces += st.surface_faces;
    stats.faces += st.faces, stats.tiles += st.tiles;
    return patch;
  };
  return WriteProducts(o, workspace, c, build, c.threads, [&] { return stats; }, timer);
}

}  // namespace seamap
