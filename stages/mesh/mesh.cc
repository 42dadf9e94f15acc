#include "seamap/mesh/mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <exception>
#include <map>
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
#include "seamap/formats/camera_views.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"
#include "decimate.h"
#include "points_surface.h"
#include "lod.h"
#include "texture.h"

namespace seamap {

bool MeshOptions::Check(std::string* why) const {
  if (!(max_error_m >= 0)) return *why = "max_error_m: expected >= 0 (m)", false;
  if (!(max_error_sigma > 0)) return *why = "max_error_sigma: expected > 0", false;
  if (!(max_normal_change_deg > 0 && max_normal_change_deg <= 180)) {
    return *why = "max_normal_change_deg: expected in (0, 180]", false;
  }
  if (tile_cells < 16 || tile_cells > 8192) return *why = "tile_cells: expected 16..8192", false;
  if (threads < 0) return *why = "threads: expected >= 0 (0: all cores)", false;
  if (!(texel_scale > 0 && texel_scale <= 1)) return *why = "texel_scale: expected in (0, 1]", false;
  if (atlas_max_px < 256 || atlas_max_px > 16384) return *why = "atlas_max_px: expected 256..16384", false;
  if (!(view_smoothness >= 0)) return *why = "view_smoothness: expected >= 0", false;
  if (colour_correction != "ortho" && colour_correction != "none") {
    return *why = "colour_correction '" + colour_correction + "': expected ortho or none", false;
  }
  if (preview_px < 64 || preview_px > 8192) return *why = "preview_px: expected 64..8192", false;
  if (lod_tile_cells < 16 || lod_tile_cells > 8192) return *why = "lod_tile_cells: expected 16..8192", false;
  if (surface != "dem" && surface != "points") return *why = "surface '" + surface + "': expected dem or points", false;
  if (!(points_voxel_m >= 0)) return *why = "points_voxel_m: expected >= 0 (m; 0: the DEM's cell)", false;
  if (!(points_trim_m >= 0)) return *why = "points_trim_m: expected >= 0 (m; 0: twice the voxel)", false;
  if (poisson_depth != 0 && (poisson_depth < 5 || poisson_depth > 14)) {
    return *why = "poisson_depth: expected 0 (from the voxel) or 5..14", false;
  }
  return true;
}

void MeshOptions::Bind(OptionTable* t) {
  t->Add("max_error_m", &max_error_m,
         "decimation bound: distance of any full-resolution vertex from the mesh (m, >= 0; 0: max_error_sigma times "
         "the DEM's median sigma)");
  t->Add("max_error_sigma", &max_error_sigma, "the bound in DEM median sigmas when max_error_m is 0 (> 0)");
  t->Add("max_normal_change_deg", &max_normal_change_deg,
         "a collapse may turn a face's normal by at most this (deg, (0, 180])");
  t->Add("tile_cells", &tile_cells, "tile edge (DEM cells, 16..8192): memory is bounded by one tile");
  t->Add("threads", &threads, "tiles decimated and views textured in parallel (0: all cores)");
  t->Add("texel_scale", &texel_scale, "texels per image pixel at most ((0, 1]; smaller when a tile's atlas would not fit)");
  t->Add("atlas_max_px", &atlas_max_px,
         "longest side of a tile's texture atlas (px, 256..16384; one per tile of the finest level of detail)");
  t->Add("view_smoothness", &view_smoothness,
         "label smoothing: cost of a neighbour textured from another view, against -log(score ratio) (>= 0)");
  t->Add("level_seams", &level_seams, "level colours at chart seams (gain per chart, per-vertex blending)");
  t->Add("colour_correction", &colour_correction,
         "ortho (the orthomosaic's fitted underwater attenuation, from its manifest) or none");
  t->Add("preview_px", &preview_px, "width of the rendered preview PNG (px, 64..8192)");
  t->Add("surface", &surface,
         "dem (the DEM's grid, decimated: a height field) or points (Poisson surface of the dense clouds: full 3-D, "
         "for overhangs and steep structure)");
  t->Add("points_voxel_m", &points_voxel_m, "surface points: the clouds thinned to one point per voxel (m, >= 0; 0: the DEM's cell)");
  t->Add("points_trim_m", &points_trim_m,
         "surface points: faces with a corner farther than this from every point are dropped (m, >= 0; 0: twice the voxel)");
  t->Add("poisson_depth", &poisson_depth, "surface points: Poisson octree depth (0: from the voxel and tile; 5..14)");
  t->Add("lod_tile_cells", &lod_tile_cells,
         "levels of detail: the finest level's tile edge (DEM cells, 16..8192); each coarser level doubles it");
}

namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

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

// The DEM's grid mesh, tile by tile: each tile triangulated and decimated
// (`threads` at a time), then merged in tile order (the same mesh for any
// thread count) into `out`, stitched by the tiles' shared border vertices;
// vertex colours from the orthomosaic when there is one.
void BuildGridSurface(const MeshOptions& o, const ProductFiles& products, const cv::Size& size,
                      const GeoRaster& header, const Eigen::Vector2d& offset, double tolerance, int threads,
                      Mesh* out, OpenMesh::VPropHandleT<float> sigma, MeshSummary* summary) {
  const bool colour = fs::exists(products.Ortho());
  cv::Size ortho_size;
  const GeoRaster ortho_header = colour ? ReadGeoTiffHeader(products.Ortho().string(), &ortho_size) : GeoRaster();
  std::map<long, Mesh::VertexHandle> shared;  // tile-border vertices already in `out`, by DEM cell
  const int t = o.tile_cells;
  const int tiles_x = std::max(1, (size.width - 1 + t - 1) / t), tiles_y = std::max(1, (size.height - 1 + t - 1) / t);
  Progress progress("mesh tiles", static_cast<int64_t>(tiles_x) * tiles_y);
  // Tiles are decimated `threads` at a time, then merged in tile order (the
  // same mesh for any thread count).
  const int num_tiles = tiles_x * tiles_y;
  for (int batch = 0; batch < num_tiles; batch += threads) {
    const int n = std::min(threads, num_tiles - batch);
    std::vector<TileMesh> built(static_cast<size_t>(n));
    std::vector<GeoRaster> wins(static_cast<size_t>(n));
    std::vector<cv::Rect> windows(static_cast<size_t>(n));
    ParallelFor(n, threads, [&](int i, int) {
      const int tx = (batch + i) % tiles_x, ty = (batch + i) / tiles_x;
      // Tiles share their border row and column of vertices.
      windows[i] = cv::Rect(tx * t, ty * t, t + 1, t + 1) & cv::Rect(0, 0, size.width, size.height);
      wins[i] = ReadGeoTiffWindow(products.Dem().string(), windows[i]);
      BuildTile(wins[i], windows[i], size.width, offset, tolerance, o.max_normal_change_deg, &built[i]);
    });
    for (int i = 0; i < n; ++i) {
      progress.Tick();
      const int tx = (batch + i) % tiles_x, ty = (batch + i) / tiles_x;
      TileMesh& tile = built[i];
      const GeoRaster& win = wins[i];
      const cv::Rect& window = windows[i];
      summary->full_faces += tile.full_faces;
      if (tile.mesh.n_faces() == 0) continue;
      ++summary->tiles;
      // The orthomosaic over the tile, for the vertices' colours.
      GeoRaster ortho_win;
      cv::Rect ortho_rect;
      if (colour) {
        const double k = header.cell_size_m / ortho_header.cell_size_m;
        ortho_rect = cv::Rect(static_cast<int>(std::floor(window.x * k)), static_cast<int>(std::floor(window.y * k)),
                              static_cast<int>(std::ceil(window.width * k)) + 1,
                              static_cast<int>(std::ceil(window.height * k)) + 1) &
                     cv::Rect(0, 0, ortho_size.width, ortho_size.height);
        ortho_win = ReadGeoTiffWindow(products.Ortho().string(), ortho_rect);
      }
      std::vector<Mesh::VertexHandle> map(tile.mesh.n_vertices());
      for (const Mesh::VertexHandle v : tile.mesh.vertices()) {
        if (tile.mesh.is_isolated(v)) continue;
        const long cell = tile.mesh.property(tile.cell, v);
        const int col = static_cast<int>(cell % size.width), row = static_cast<int>(cell / size.width);
        const bool border = col == window.x || row == window.y || col == window.x + window.width - 1 ||
                            row == window.y + window.height - 1;
        if (border) {
          const auto it = shared.find(cell);
          if (it != shared.end()) {
            map[v.idx()] = it->second;
            continue;
          }
        }
        const Mesh::VertexHandle w = out->add_vertex(tile.mesh.point(v));
        out->property(sigma, w) = win.bands[1].at<float>(row - window.y, col - window.x);
        Mesh::Color rgb(128, 128, 128);
        if (colour) {
          const Mesh::Point& p = tile.mesh.point(v);
          const int oc = static_cast<int>(std::floor((p[0] + offset.x() - ortho_win.x0) / ortho_win.cell_size_m));
          const int orow = static_cast<int>(std::floor((ortho_win.y0 - (p[1] + offset.y())) / ortho_win.cell_size_m));
          if (oc >= 0 && orow >= 0 && oc < ortho_win.Width() && orow < ortho_win.Height() &&
              ortho_win.bands[3].at<float>(orow, oc) > 0) {
            rgb = Mesh::Color(cv::saturate_cast<uint8_t>(ortho_win.bands[0].at<float>(orow, oc)),
                              cv::saturate_cast<uint8_t>(ortho_win.bands[1].at<float>(orow, oc)),
                              cv::saturate_cast<uint8_t>(ortho_win.bands[2].at<float>(orow, oc)));
          }
        }
        out->set_color(w, rgb);
        map[v.idx()] = w;
        if (border) shared[cell] = w;
      }
      for (const Mesh::FaceHandle f : tile.mesh.faces()) {
        std::vector<Mesh::VertexHandle> corners;
        for (const Mesh::VertexHandle v : tile.mesh.fv_range(f)) corners.push_back(map[v.idx()]);
        if (!out->add_face(corners).is_valid()) {
          throw Error(fmt::format("mesh: tile ({}, {}) does not stitch to its neighbours", tx, ty));
        }
      }
    }
  }
  progress.Finish();
}

// The dense clouds' full-3-D surface (mesh.surface: points).
mesh::PointSurfaceStats BuildPointSurface(const MeshOptions& o, const Workspace& workspace, const MissionInfo& info,
                                          const LocalNedFrame& frame, const std::vector<CameraView>& views,
                                          const GeoRaster& header, const Eigen::Vector2d& offset, double tolerance,
                                          int threads, Mesh* out, OpenMesh::VPropHandleT<float> sigma) {
  const DenseChunks chunks = ReadDenseChunks(workspace, info.utm.Epsg());
  // Each pair's left camera centre, in the mesh's frame.
  std::vector<Eigen::Vector3d> centres;
  for (const CameraView& v : views) {
    const GeodeticPoint g = frame.ToGeodetic(v.centre);
    const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, info.utm);
    centres.emplace_back(en.x() - offset.x(), en.y() - offset.y(), g.height_m);
  }
  mesh::PointSurfaceSettings ps;
  ps.voxel_m = o.points_voxel_m > 0 ? o.points_voxel_m : header.cell_size_m;
  ps.trim_m = o.points_trim_m > 0 ? o.points_trim_m : 2 * ps.voxel_m;
  ps.tile_m = o.tile_cells * header.cell_size_m;
  ps.depth = o.poisson_depth;
  ps.tolerance_m = tolerance;
  ps.max_normal_change_deg = o.max_normal_change_deg;
  ps.threads = threads;
  return mesh::BuildPointSurface(chunks.clouds, chunks.cloud_infos, Eigen::Vector3d(offset.x(), offset.y(), 0), centres, ps, out, sigma);
}

}  // namespace

MeshSummary RunMesh(const MeshOptions& o, const Workspace& workspace) {
  LogStageHeading("mesh");
  const Timer timer;
  const IngestFiles ingest = workspace.Ingest();
  const ProductFiles products = workspace.Products();
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!info.georeferenced) {
    throw InputError(ingest.MissionInfo().string(), 0, "the survey is not georeferenced: a terrain mesh needs its CRS");
  }
  if (!fs::exists(products.Dem())) throw IoError(products.Dem().string(), "missing: run seamap dem first");
  cv::Size size;
  const GeoRaster header = ReadGeoTiffHeader(products.Dem().string(), &size);
  if (header.epsg != info.utm.Epsg()) {
    throw InputError(products.Dem().string(), 0,
                     fmt::format("EPSG {} differs from the mission's {}", header.epsg, info.utm.Epsg()));
  }
  const double median_sigma = MedianSigma(products.Dem().string());
  const double tolerance = o.max_error_m > 0 ? o.max_error_m : o.max_error_sigma * median_sigma;
  if (!(tolerance > 0)) {
    throw InputError(products.Dem().string(), 0,
                     "no elevation with a sigma: the DEM is empty (or set mesh.max_error_m for a DEM without sigma)");
  }
  // Vertices less a round offset (km), so that float32 keeps sub-millimetre.
  const Eigen::Vector2d offset(std::floor(header.x0 / 1000) * 1000,
                               std::floor((header.y0 - size.height * header.cell_size_m) / 1000) * 1000);
  const bool colour = o.surface == "dem" && fs::exists(products.Ortho());

  Mesh out;
  out.request_vertex_colors();
  OpenMesh::VPropHandleT<float> sigma;
  out.add_property(sigma, "sigma");
  out.property(sigma).set_persistent(true);
  MeshSummary summary;
  summary.max_error_m = tolerance;
  const int threads = ThreadCount(o.threads);
  PinholeCamera camera;
  const std::vector<CameraView> views = ReadLeftCameraViews(workspace, &camera);
  const LocalNedFrame frame(info.origin);
  if (o.surface == "dem") {
    BuildGridSurface(o, products, size, header, offset, tolerance, threads, &out, sigma, &summary);
  } else {
    const mesh::PointSurfaceStats points = BuildPointSurface(o, workspace, info, frame, views, header, offset, tolerance, threads, &out, sigma);
    summary.full_faces = points.surface_faces;
    summary.points_used = points.points_used;
    summary.tiles = points.tiles;
  }
  summary.vertices = static_cast<long>(out.n_vertices());
  summary.faces = static_cast<long>(out.n_faces());
  if (summary.faces == 0) throw InputError(products.Dem().string(), 0, "no elevations to mesh: the DEM is empty");

  // The PLY, held back (uncommitted) until everything else is written.
  AtomicFile ply(products.Mesh());
  {
    const OpenMesh::IO::Options options = OpenMesh::IO::Options::Binary | OpenMesh::IO::Options::VertexColor |
                                          OpenMesh::IO::Options::Custom;
    if (!OpenMesh::IO::write_mesh(out, ply.stream(), ".ply", options)) {
      throw IoError(products.Mesh().string(), "PLY write failed");
    }
  }
  // From here on the mesh is plain arrays, in the products' frame (local)
  // and in the mission's NED frame (exactly: UTM -> geodetic -> NED per
  // vertex) for the views.
  std::vector<Eigen::Vector3d> ned(out.n_vertices()), local(out.n_vertices());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Mesh::VertexHandle v : out.vertices()) {
    const Mesh::Point& p = out.point(v);
    local[v.idx()] = Eigen::Vector3d(p[0], p[1], p[2]);
    lo = lo.cwiseMin(local[v.idx()]), hi = hi.cwiseMax(local[v.idx()]);
    const Eigen::Vector2d ll = UtmToGeodetic(Eigen::Vector2d(p[0] + offset.x(), p[1] + offset.y()), info.utm);
    ned[v.idx()] = frame.ToNed({ll.x(), ll.y(), p[2]});
  }
  std::vector<std::array<int, 3>> faces;
  faces.reserve(out.n_faces());
  for (const Mesh::FaceHandle f : out.faces()) {
    std::array<int, 3> corners{};
    int j = 0;
    for (const Mesh::VertexHandle v : out.fv_range(f)) corners[j++] = v.idx();
    faces.push_back(corners);
  }
  out = Mesh();

  // The texture, from the views at their optimised poses, tile by tile with
  // the levels of detail: the finest tiles' atlases are the mesh's.
  mesh::TextureSettings ts;
  ts.texel_scale = o.texel_scale;
  ts.atlas_max_px = o.atlas_max_px;
  ts.smoothness = o.view_smoothness;
  ts.level_seams = o.level_seams;
  ts.threads = threads;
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
  const nlohmann::json georef_base = {
      {"crs", fmt::format("EPSG:{}", header.epsg)},
      {"crs_name", "WGS 84 / UTM zone " + info.utm.Name()},
      {"crs_wkt", CrsWkt(header.epsg)},
      {"offset_m", {offset.x(), offset.y(), 0.0}},
      {"axes", "x easting, y northing, z ellipsoidal height (m, up; the seafloor below sea level is negative); add "
               "offset_m for the CRS"}};
  workspace.CreateDirectories();
  fs::create_directories(workspace.Mesh().dir);
  mesh::LodSettings lod;
  lod.tile_m = o.lod_tile_cells * header.cell_size_m;
  lod.finest_error_m = tolerance;
  lod.max_normal_change_deg = o.max_normal_change_deg;
  lod.height_field = o.surface == "dem";
  lod.texture = ts;
  mesh::PreviewRenderer preview(lo, hi, o.preview_px);
  StagingDir tiles_dir(products.Tiles());
  const mesh::LodResult lods =
      mesh::WriteLevelsOfDetail(local, ned, faces, camera, views, lod, georef_base, tiles_dir.path(), &preview);
  ned = {};
  summary.textured_faces = lods.textured_faces;
  summary.charts = lods.charts;
  summary.atlases = static_cast<int>(lods.atlases.size());
  summary.atlas_width = lods.largest_atlas_width;
  summary.atlas_height = lods.largest_atlas_height;
  summary.texel_scale = lods.texel_scale;
  summary.seam_step_raw = lods.seam_step_raw;
  summary.seam_step_levelled = lods.seam_step_levelled;
  summary.lod_levels = static_cast<int>(lods.index["levels"].size());
  for (const auto& level : lods.index["levels"]) summary.lod_tiles += static_cast<int>(level["tiles"].size());

  // The products: the textured OBJ (its materials the finest tiles'
  // atlases), the preview, the georeferencing sidecar and .prj, written in
  // a scratch folder and renamed into place once all are written, after the
  // tiles, with the PLY last.
  const StagingDir scratch(products.dir / ".mesh");  // (never committed: removed on the way out)
  std::vector<std::string> maps;
  std::vector<fs::path> tile_objs;
  for (const std::string& atlas : lods.atlases) {
    maps.push_back((products.Tiles().filename() / atlas).generic_string());
    tile_objs.push_back(fs::path(tiles_dir.path() / atlas).replace_extension(".obj"));
  }
  local = {};
  faces = {};
  mesh::JoinTileObjs(tile_objs, maps, scratch.path() / products.MeshObj().filename());
  WritePngAtomic(scratch.path() / products.MeshPreview().filename(), preview.Image());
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
  WriteFileAtomic(scratch.path() / products.MeshGeoref().filename(), georef.dump(2) + "\n");
  WriteFileAtomic(scratch.path() / products.MeshPrj().filename(), EsriWkt(header.epsg) + "\n");
  tiles_dir.Commit();
  for (const fs::path& file : {products.MeshMtl(), products.MeshObj(), products.MeshPreview(), products.MeshGeoref(),
                               products.MeshPrj()}) {
    fs::rename(scratch.path() / file.filename(), file);
  }
  ply.Commit();

  summary.wall_time_s = timer.ElapsedSeconds();
  summary.faces_per_s = summary.full_faces / std::max(1e-9, summary.wall_time_s);
  OptionTable table("mesh");
  MeshOptions copy = o;
  copy.Bind(&table);
  StageManifest manifest;
  manifest.stage = "mesh";
  manifest.inputs = {products.Dem(), ingest.Images(), workspace.Optimize().Poses(), workspace.Optimize().Rig()};
  if (o.surface == "points") manifest.inputs.push_back(workspace.Dense().Manifest());
  if (colour) manifest.inputs.push_back(products.Ortho());
  if (o.colour_correction == "ortho") manifest.inputs.push_back(workspace.Ortho().Manifest());
  manifest.outputs = workspace.MeshOutputs();
  manifest.options = table.Values();
  manifest.summary = {{"surface", o.surface},             {"points_used", summary.points_used},
                      {"vertices", summary.vertices},   {"faces", summary.faces},
                      {"full_faces", summary.full_faces}, {"tiles", summary.tiles},
                      {"max_error_m", tolerance},         {"dem_median_sigma_m", median_sigma},
                      {"coloured", colour},               {"offset_m", {offset.x(), offset.y(), 0.0}},
                      {"textured_faces", summary.textured_faces},
                      {"textured_fraction", double(summary.textured_faces) / summary.faces},
                      {"charts", summary.charts},
                      {"atlases", summary.atlases},
                      {"largest_atlas_px", {summary.atlas_width, summary.atlas_height}},
                      {"texel_scale", summary.texel_scale},
                      {"seam_step_raw_grey", summary.seam_step_raw},
                      {"seam_step_levelled_grey", summary.seam_step_levelled},
                      {"preview_exaggeration", preview.exaggeration()},
                      {"lod_levels", summary.lod_levels},
                      {"lod_tiles", summary.lod_tiles}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, workspace.Mesh().Manifest());
  spdlog::info("mesh: texture {:.2f} % of faces from {} charts in {} tile atlases (largest {}x{}, at least {:.2f} "
               "texels/px), seam step {:.1f} -> {:.1f} grey",
               100.0 * summary.textured_faces / summary.faces, summary.charts, summary.atlases, summary.atlas_width,
               summary.atlas_height, summary.texel_scale, summary.seam_step_raw, summary.seam_step_levelled);
  spdlog::info("mesh: {} faces ({:.1f}x fewer than the grid's {}), {} vertices, {} tiles, bound {:.4f} m; {:.0f} faces/s, "
               "{:.1f} s",
               summary.faces, double(summary.full_faces) / summary.faces, summary.full_faces, summary.vertices,
               summary.tiles, tolerance, summary.faces_per_s, summary.wall_time_s);
  return summary;
}

}  // namespace seamap
