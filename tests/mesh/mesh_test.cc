// seamap mesh on constructed DEMs seen by constructed cameras: the
// decimation's error bound on an analytic surface, the georeferencing
// (offset, CRS) read back, the PLY and the textured OBJ through OpenMesh's
// and PCL's readers, the texture against the pattern the images show, the
// choice of an unoccluded view, a tiled mesh against an untiled one, and bad
// input.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <opencv2/imgproc.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pcl/PolygonMesh.h>
#include <pcl/TextureMesh.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/image.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"
#include "seamap/geometry/rotation.h"
#include "seamap/mesh/mesh.h"
#include "support/test_support.h"
#include "texture.h"

namespace seamap {
namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

constexpr int kEpsg = 32755;
constexpr double kX0 = 576100.0, kY0 = 5230300.0, kCell = 0.02;
constexpr int kWidth = 300, kHeight = 200;

// A rolling seafloor: slopes up to about 25 degrees.
double Surface(double x, double y) {
  const double u = x - kX0, v = kY0 - y;
  return -30.0 + 0.15 * std::sin(u / 0.5) * std::cos(v / 0.4) + 0.05 * u;
}

// What the images show: 25 cm squares, red and blue (BGR).
cv::Vec3b Pattern(double x, double y) {
  const long i = static_cast<long>(std::floor((x - kX0) / 0.25)) + static_cast<long>(std::floor((y - kY0) / 0.25));
  return i % 2 ? cv::Vec3b(60, 60, 200) : cv::Vec3b(220, 160, 40);
}
// Distance to the nearest square edge.
double PatternEdgeDistance(double x, double y) {
  auto d = [](double v) { const double f = v / 0.25 - std::floor(v / 0.25); return 0.25 * std::min(f, 1 - f); };
  return std::min(d(x - kX0), d(y - kY0));
}

PinholeCamera TestCamera() {
  PinholeCamera c;
  c.width = 320, c.height = 240, c.fx = c.fy = 250, c.cx = 159.5, c.cy = 119.5;
  return c;
}

// Twelve nadir cameras 2 m above the surface, image x east and y south,
// rendered by ray casting the analytic surface (UTM through an affine map of
// NED about each camera's nadir point), written as the optimised poses and
// rig with the image list.
void WriteViews(const Workspace& w, const MissionInfo& info) {
  const PinholeCamera cam = TestCamera();
  const LocalNedFrame frame(info.origin);
  auto ned_of = [&](double x, double y, double h) {
    const Eigen::Vector2d ll = UtmToGeodetic({x, y}, info.utm);
    return frame.ToNed({ll.x(), ll.y(), h});
  };
  auto utm_of = [&](const Eigen::Vector3d& ned) { return NedToUtm(frame, info.utm, ned); };
  fs::create_directories(w.Optimize().dir);
  const fs::path images = w.Ingest().dir.parent_path().parent_path() / "images";
  fs::create_directories(images);
  RigFile rig;
  rig.stereo.left = rig.stereo.right = cam;
  rig.stereo.right_from_left.translation = Eigen::Vector3d(-0.1, 0, 0);
  WriteRigFile(rig, w.Optimize().Rig().string());
  std::vector<PosePrior> poses;
  std::vector<ImagePair> pairs;
  const double cx = kX0 + 0.5 * kWidth * kCell, cy = kY0 - 0.5 * kHeight * kCell;
  for (const double dn : {-1.3, 0.0, 1.3}) {
    for (const double de : {-2.4, -0.8, 0.8, 2.4}) {
      PosePrior p;
      p.index = static_cast<int>(poses.size());
      p.time_s = p.index;
      const double x = cx + de, y = cy + dn;
      p.position_ned_m = ned_of(x, y, Surface(x, y) + 2.0);
      p.rpy_rad = Eigen::Vector3d(0, 0, M_PI / 2);
      const Rigid3 world_from_camera = p.WorldFromVehicle();
      // NED -> (x, y, h), affine about the nadir point.
      const Eigen::Vector3d n0 = p.position_ned_m + Eigen::Vector3d(0, 0, 2);
      const Eigen::Vector3d u0 = utm_of(n0);
      Eigen::Matrix3d jac;
      for (int a = 0; a < 3; ++a) {
        jac.col(a) = (utm_of(n0 + Eigen::Vector3d::Unit(a)) - utm_of(n0 - Eigen::Vector3d::Unit(a))) / 2;
      }
      cv::Mat image(cam.height, cam.width, CV_8UC3);
      for (int v = 0; v < cam.height; ++v) {
        for (int u = 0; u < cam.width; ++u) {
          const Eigen::Vector3d ray = world_from_camera.rotation * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1);
          double t = 2.0 / ray.z();
          Eigen::Vector3d q;
          for (int it = 0; it < 8; ++it) {
            q = u0 + jac * (p.position_ned_m + t * ray - n0);
            const double dh_dt = jac.row(2).dot(ray);
            t -= (q.z() - Surface(q.x(), q.y())) / dh_dt;
          }
          image.at<cv::Vec3b>(v, u) = Pattern(q.x(), q.y());
        }
      }
      const fs::path file = images / ("view" + std::to_string(p.index) + ".png");
      cv::imwrite(file.string(), image);
      ImagePair pair;
      pair.index = p.index;
      pair.time_s = p.time_s;
      pair.left = pair.right = fs::absolute(file).string();
      pairs.push_back(pair);
      poses.push_back(p);
    }
  }
  WritePosePriors(poses, w.Optimize().Poses().string());
  WriteImageList(pairs, w.Ingest().Images().string());
}

// Mesh options for these workspaces: no orthomosaic, so no colour correction.
MeshOptions Options() {
  MeshOptions o;
  o.colour_correction = "none";
  return o;
}

// A georeferenced workspace whose DEM is `height` over the grid (NaN where
// `hole` holds), sigma 5 mm, with the cameras of WriteViews.
fs::path MakeWorkspace(const std::string& name, const std::function<bool(int, int)>& hole = nullptr,
                       int epsg = kEpsg) {
  const fs::path out = testing::FreshDir(name) / "out";
  const Workspace w(out);
  w.CreateDirectories();
  fs::create_directories(w.Ingest().dir);
  MissionInfo info;
  info.name = "constructed";
  info.origin = {-43.0723, 147.9455, 0.0};
  info.utm = UtmZoneOf(info.origin.latitude_deg, info.origin.longitude_deg);
  WriteMissionInfo(info, w.Ingest().MissionInfo().string());
  GeoRaster dem;
  dem.x0 = kX0;
  dem.y0 = kY0;
  dem.cell_size_m = kCell;
  dem.epsg = epsg;
  cv::Mat z(kHeight, kWidth, CV_32F), s(kHeight, kWidth, CV_32F, cv::Scalar(0.005));
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      z.at<float>(r, c) = hole && hole(c, r) ? NAN : static_cast<float>(Surface(dem.CellX(c), dem.CellY(r)));
    }
  }
  dem.bands = {z, s, cv::Mat(kHeight, kWidth, CV_32F, cv::Scalar(4)), cv::Mat(kHeight, kWidth, CV_32F, cv::Scalar(0))};
  dem.band_names = {"elevation_m", "sigma_m", "count", "source"};
  WriteGeoTiff(dem, w.Products().Dem().string());
  WriteViews(w, info);
  return out;
}

Eigen::Vector3d Offset(const fs::path& out) {
  const auto j = nlohmann::json::parse(ReadTextFile(Workspace(out).Products().MeshGeoref()));
  return {j["offset_m"][0].get<double>(), j["offset_m"][1].get<double>(), j["offset_m"][2].get<double>()};
}

Mesh ReadMesh(const fs::path& out) {
  Mesh m;
  EXPECT_TRUE(OpenMesh::IO::read_mesh(m, Workspace(out).Products().Mesh().string()));
  return m;
}

// The mesh's height at every DEM cell centre (NaN outside it), by
// barycentric interpolation in each face.
cv::Mat Rasterize(const Mesh& m, const Eigen::Vector3d& offset) {
  cv::Mat z(kHeight, kWidth, CV_32F, cv::Scalar(NAN));
  for (const Mesh::FaceHandle f : m.faces()) {
    std::vector<Eigen::Vector3d> p;
    for (const Mesh::VertexHandle v : m.fv_range(f)) {
      const Mesh::Point& q = m.point(v);
      p.emplace_back(q[0] + offset.x(), q[1] + offset.y(), q[2] + offset.z());
    }
    const double cmin = std::min({p[0].x(), p[1].x(), p[2].x()}), cmax = std::max({p[0].x(), p[1].x(), p[2].x()});
    const double ymin = std::min({p[0].y(), p[1].y(), p[2].y()}), ymax = std::max({p[0].y(), p[1].y(), p[2].y()});
    const int c0 = std::max(0, static_cast<int>(std::floor((cmin - kX0) / kCell - 0.5)));
    const int c1 = std::min(kWidth - 1, static_cast<int>(std::ceil((cmax - kX0) / kCell - 0.5)));
    const int r0 = std::max(0, static_cast<int>(std::floor((kY0 - ymax) / kCell - 0.5)));
    const int r1 = std::min(kHeight - 1, static_cast<int>(std::ceil((kY0 - ymin) / kCell - 0.5)));
    const double det = (p[1].x() - p[0].x()) * (p[2].y() - p[0].y()) - (p[2].x() - p[0].x()) * (p[1].y() - p[0].y());
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const double x = kX0 + (c + 0.5) * kCell, y = kY0 - (r + 0.5) * kCell;
        const double b1 = ((x - p[0].x()) * (p[2].y() - p[0].y()) - (p[2].x() - p[0].x()) * (y - p[0].y())) / det;
        const double b2 = ((p[1].x() - p[0].x()) * (y - p[0].y()) - (x - p[0].x()) * (p[1].y() - p[0].y())) / det;
        const double b0 = 1 - b1 - b2;
        // (float32 vertices: a cell centre on an edge may land 1e-5 m outside)
        if (b0 < -1e-3 || b1 < -1e-3 || b2 < -1e-3) continue;
        z.at<float>(r, c) = static_cast<float>(b0 * p[0].z() + b1 * p[1].z() + b2 * p[2].z());
      }
    }
  }
  return z;
}

// Largest |mesh - surface| over the cell centres, and the fraction covered.
std::pair<double, double> MaxError(const cv::Mat& z) {
  double worst = 0;
  long covered = 0;
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      if (std::isnan(z.at<float>(r, c))) continue;
      ++covered;
      worst = std::max(worst, std::abs(z.at<float>(r, c) - Surface(kX0 + (c + 0.5) * kCell, kY0 - (r + 0.5) * kCell)));
    }
  }
  return {worst, double(covered) / (kWidth * kHeight)};
}

TEST(Mesh, DecimationKeepsItsErrorBoundOnAnAnalyticSurface) {
  const fs::path out = MakeWorkspace("Mesh.Bound");
  MeshOptions o = Options();
  o.max_error_m = 0.004;
  const MeshSummary s = RunMesh(o, Workspace(out));
  EXPECT_EQ(s.full_faces, 2L * (kWidth - 1) * (kHeight - 1));
  const Mesh m = ReadMesh(out);
  EXPECT_EQ(static_cast<long>(m.n_faces()), s.faces);
  const auto [worst, covered] = MaxError(Rasterize(m, Offset(out)));
  EXPECT_EQ(covered, 1.0);
  // The bound is on the distance to the mesh; vertically, at slopes up to
  // about 25 degrees, that is at most 1 / cos(25 deg) = 1.10 times more.
  EXPECT_LT(worst, 1.1 * o.max_error_m) << worst;
  EXPECT_GT(worst, 0.3 * o.max_error_m) << worst;  // the budget is used
  EXPECT_LT(s.faces * 10, s.full_faces) << s.faces;
  // The default bound: 1.5 DEM median sigmas (7.5 mm).
  const MeshSummary d = RunMesh(Options(), Workspace(out));
  EXPECT_NEAR(d.max_error_m, 0.0075, 1e-6);
  EXPECT_LT(d.faces, s.faces);
}

TEST(Mesh, GeoreferencingOffsetAndCrsRoundTrip) {
  const fs::path out = MakeWorkspace("Mesh.Georef");
  RunMesh(Options(), Workspace(out));
  const Eigen::Vector3d offset = Offset(out);
  EXPECT_EQ(offset.x(), 576000.0);
  EXPECT_EQ(offset.y(), 5230000.0);
  const auto j = nlohmann::json::parse(ReadTextFile(Workspace(out).Products().MeshGeoref()));
  EXPECT_EQ(j["crs"], "EPSG:32755");
  EXPECT_NE(j["crs_wkt"].get<std::string>().find("UTM zone 55S"), std::string::npos);
  const std::string prj = ReadTextFile(Workspace(out).Products().MeshPrj());
  EXPECT_EQ(prj.rfind("PROJCS[\"WGS_1984_UTM_Zone_55S\"", 0), 0u) << prj;
  // Every vertex is a DEM cell centre, at its elevation, to float32's precision.
  const Mesh m = ReadMesh(out);
  for (const Mesh::VertexHandle v : m.vertices()) {
    const Mesh::Point& p = m.point(v);
    const double x = p[0] + offset.x(), y = p[1] + offset.y();
    const double fc = (x - kX0) / kCell - 0.5, fr = (kY0 - y) / kCell - 0.5;
    ASSERT_NEAR(fc, std::round(fc), 1e-3) << x;
    ASSERT_NEAR(fr, std::round(fr), 1e-3) << y;
    ASSERT_NEAR(p[2], Surface(kX0 + (std::round(fc) + 0.5) * kCell, kY0 - (std::round(fr) + 0.5) * kCell), 1e-5);
  }
  // PCL reads the PLY with its per-vertex sigma (the DEM's).
  pcl::PolygonMesh pm;
  ASSERT_EQ(pcl::io::loadPLYFile(Workspace(out).Products().Mesh().string(), pm), 0);
  EXPECT_EQ(pm.polygons.size(), m.n_faces());
  EXPECT_EQ(static_cast<size_t>(pm.cloud.width) * pm.cloud.height, m.n_vertices());
  const auto sigma = std::find_if(pm.cloud.fields.begin(), pm.cloud.fields.end(),
                                  [](const pcl::PCLPointField& f) { return f.name == "sigma"; });
  ASSERT_NE(sigma, pm.cloud.fields.end());
  float first = 0;
  std::memcpy(&first, &pm.cloud.data[sigma->offset], sizeof(float));
  EXPECT_NEAR(first, 0.005, 1e-7);
}

TEST(Mesh, TiledAndUntiledMeshesAgree) {
  // A hole, so that tiles meet data boundaries too.
  const fs::path out = MakeWorkspace("Mesh.Tiles", [](int c, int r) { return std::hypot(c - 140, r - 90) < 12; });
  MeshOptions o = Options();
  o.max_error_m = 0.004;
  o.lod_tile_cells = 64;
  o.tile_cells = 4096;  // (one build tile: the whole survey)
  const MeshSummary one = RunMesh(o, Workspace(out));
  const cv::Mat z_one = Rasterize(ReadMesh(out), Offset(out));
  o.tile_cells = 100;  // (rounded up to 64 times a power of two: 128)
  const MeshSummary tiled = RunMesh(o, Workspace(out));
  EXPECT_EQ(tiled.tiles, 6);
  const Mesh m = ReadMesh(out);
  const cv::Mat z_tiled = Rasterize(m, Offset(out));
  // One connected surface: no vertex twice, no boundary but the outline and the hole's.
  long boundary_edges = 0;
  for (const Mesh::EdgeHandle e : m.edges()) boundary_edges += m.is_boundary(e);
  const double perimeter_edges = 2.0 * (kWidth - 1 + kHeight - 1);
  EXPECT_LT(boundary_edges, perimeter_edges + 200) << boundary_edges;
  EXPECT_EQ(cv::countNonZero(z_one == z_one), cv::countNonZero(z_tiled == z_tiled));
  EXPECT_LT(MaxError(z_tiled).first, 1.1 * o.max_error_m);
  double worst = 0;
  for (int r = 0; r < kHeight; ++r)
    for (int c = 0; c < kWidth; ++c)
      if (!std::isnan(z_one.at<float>(r, c))) worst = std::max(worst, double(std::abs(z_one.at<float>(r, c) - z_tiled.at<float>(r, c))));
  EXPECT_LT(worst, 2.2 * o.max_error_m);
  // Tile borders keep two rows of the grid's faces: more faces, the more so
  // for small tiles (measured: 8 218 against 4 272 with 128-cell tiles;
  // 512-cell tiles are the default).
  EXPECT_LT(tiled.faces, 3 * one.faces) << one.faces;
}

TEST(Mesh, LevelsOfDetailNestAndKeepTheirErrorBounds) {
  const fs::path out = MakeWorkspace("Mesh.Lod");
  MeshOptions o = Options();
  o.lod_tile_cells = 64;  // 1.28 m: 5 x 4 tiles at the finest level
  const MeshSummary s = RunMesh(o, Workspace(out));
  const fs::path tiles = Workspace(out).Products().Tiles();
  const auto index = nlohmann::json::parse(ReadTextFile(Workspace(out).Products().TilesIndex()));
  ASSERT_EQ(index["levels"].size(), 4u);
  EXPECT_EQ(s.lod_levels, 4);
  EXPECT_EQ(index["levels"][0]["tiles"].size(), 1u);
  EXPECT_EQ(index["levels"][3]["tiles"].size(), 20u);
  EXPECT_EQ(index["levels"][3]["faces"].get<long>(), s.faces);
  EXPECT_EQ(index["crs"], "EPSG:32755");
  const Eigen::Vector3d offset = Offset(out);
  long previous_faces = 0;
  for (const auto& level : index["levels"]) {
    const double error = level["geometric_error_m"].get<double>();
    EXPECT_GT(level["faces"].get<long>(), previous_faces);
    previous_faces = level["faces"].get<long>();
    cv::Mat z(kHeight, kWidth, CV_32F, cv::Scalar(NAN));
    long level_textured = 0;
    for (const auto& tile : level["tiles"]) {
      Mesh m;
      m.request_halfedge_texcoords2D();
      OpenMesh::IO::Options options = OpenMesh::IO::Options::FaceTexCoord;
      ASSERT_TRUE(OpenMesh::IO::read_mesh(m, (tiles / tile["file"].get<std::string>()).string(), options));
      EXPECT_EQ(static_cast<long>(m.n_faces()), tile["faces"].get<long>());
      level_textured += tile["textured_faces"].get<long>();
      for (const Mesh::HalfedgeHandle h : m.halfedges()) {
        if (m.is_boundary(h)) continue;
        const Mesh::TexCoord2D t = m.texcoord2D(h);
        ASSERT_TRUE(t[0] >= 0 && t[0] <= 1 && t[1] >= 0 && t[1] <= 1);
      }
      // Its children lie inside it.
      for (const auto& child : tile["children"]) {
        bool found = false;
        for (const auto& finer : index["levels"][level["level"].get<int>() + 1]["tiles"]) {
          if (finer["file"] != child) continue;
          found = true;
          for (int a = 0; a < 2; ++a) {  // (horizontally: a coarse tile may drop the lowest vertex)
            EXPECT_GE(finer["bounds_m"][a].get<double>(), tile["bounds_m"][a].get<double>() - 1e-3);
            EXPECT_LE(finer["bounds_m"][a + 3].get<double>(), tile["bounds_m"][a + 3].get<double>() + 1e-3);
          }
        }
        EXPECT_TRUE(found) << child;
      }
      const cv::Mat part = Rasterize(m, offset);
      part.copyTo(z, part == part);
    }
    // The level covers the surface, no farther from it than its error (the
    // vertical bound at these slopes, as above).
    const auto [worst, covered] = MaxError(z);
    EXPECT_GT(covered, 0.999) << "level " << level["level"];
    EXPECT_GE(level_textured, 0.98 * level["faces"].get<long>()) << "level " << level["level"];
    // (The bound holds at the finest mesh's vertices; between them a coarse
    // face strays further: measured up to 1.47x.)
    EXPECT_LT(worst, 1.6 * error) << "level " << level["level"];
  }
  EXPECT_LT(index["levels"][0]["faces"].get<long>() * 3, s.faces);
}

TEST(Mesh, TextureShowsWhatTheImagesShowWhereTheyShowIt) {
  const fs::path out = MakeWorkspace("Mesh.Texture");
  const MeshSummary s = RunMesh(Options(), Workspace(out));
  EXPECT_GE(s.textured_faces, 0.98 * s.faces) << s.textured_faces << " of " << s.faces;
  const ProductFiles p = Workspace(out).Products();
  // PCL reads the OBJ: its faces, one material per finest tile, naming the
  // tile's atlas.
  const nlohmann::json index = nlohmann::json::parse(ReadTextFile(p.TilesIndex()));
  const nlohmann::json& finest = index["levels"].back()["tiles"];
  ASSERT_EQ(s.atlases, static_cast<int>(finest.size()));
  ASSERT_GT(s.atlases, 1);  // (the texture is tiled here)
  pcl::TextureMesh tm;
  ASSERT_EQ(pcl::io::loadOBJFile(p.MeshObj().string(), tm), 0);
  ASSERT_EQ(tm.tex_materials.size(), finest.size());
  long pcl_faces = 0;
  for (const auto& polygons : tm.tex_polygons) pcl_faces += static_cast<long>(polygons.size());
  EXPECT_EQ(pcl_faces, s.faces);
  for (const pcl::TexMaterial& material : tm.tex_materials) {
    EXPECT_TRUE(fs::exists(p.dir / material.tex_file)) << material.tex_file;
  }
  // OpenMesh reads it with its texture coordinates and each face's texture.
  Mesh m;
  m.request_halfedge_texcoords2D();
  m.request_face_texture_index();
  OpenMesh::IO::Options options = OpenMesh::IO::Options::FaceTexCoord;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(m, p.MeshObj().string(), options));
  EXPECT_TRUE(options.check(OpenMesh::IO::Options::FaceTexCoord));
  EXPECT_EQ(static_cast<long>(m.n_faces()), s.faces);
  OpenMesh::MPropHandleT<std::map<int, std::string>> mapping;
  ASSERT_TRUE(m.get_property_handle(mapping, "TextureMapping"));
  std::map<int, cv::Mat> atlases;
  for (const auto& [id, file] : m.property(mapping)) {
    atlases[id] = cv::imread((p.dir / file).string());
    ASSERT_FALSE(atlases[id].empty()) << file;
    EXPECT_LE(std::max(atlases[id].cols, atlases[id].rows), s.atlas_width > s.atlas_height ? s.atlas_width : s.atlas_height);
  }
  EXPECT_EQ(atlases.size(), finest.size());
  const Eigen::Vector3d offset = Offset(out);
  long checked = 0, right = 0, untextured = 0;
  for (const Mesh::FaceHandle f : m.faces()) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector2d> uv;
    ASSERT_TRUE(atlases.count(m.texture_index(f))) << m.texture_index(f);
    const cv::Mat& atlas = atlases[m.texture_index(f)];
    for (const Mesh::HalfedgeHandle h : m.fh_range(f)) {
      const Mesh::Point& q = m.point(m.to_vertex_handle(h));
      centre += Eigen::Vector3d(q[0], q[1], q[2]) / 3;
      const Mesh::TexCoord2D t = m.texcoord2D(h);
      ASSERT_TRUE(t[0] >= 0 && t[0] <= 1 && t[1] >= 0 && t[1] <= 1) << t[0] << " " << t[1];
      uv.emplace_back(t[0] * atlas.cols, (1 - t[1]) * atlas.rows);
    }
    const double area = (uv[1] - uv[0]).x() * (uv[2] - uv[0]).y() - (uv[2] - uv[0]).x() * (uv[1] - uv[0]).y();
    if (area == 0) {
      ++untextured;
      continue;
    }
    const Eigen::Vector2d c = (uv[0] + uv[1] + uv[2]) / 3;
    const double x = centre.x() + offset.x(), y = centre.y() + offset.y();
    if (PatternEdgeDistance(x, y) < 0.03) continue;
    ++checked;
    const cv::Vec3b got = atlas.at<cv::Vec3b>(static_cast<int>(c.y()), static_cast<int>(c.x()));
    const cv::Vec3b want = Pattern(x, y);
    int worst = 0;
    for (int ch = 0; ch < 3; ++ch) worst = std::max(worst, std::abs(got[ch] - want[ch]));
    right += worst < 40;
  }
  EXPECT_EQ(untextured, s.faces - s.textured_faces);
  EXPECT_GT(checked, s.faces / 4);
  // The views agree here: levelling must not make their seams worse.
  EXPECT_LT(s.seam_step_levelled, s.seam_step_raw + 1.0);
  EXPECT_GT(right, 0.98 * checked) << right << " of " << checked;
  // The preview shows the mesh.
  const cv::Mat preview = cv::imread(p.MeshPreview().string());
  ASSERT_FALSE(preview.empty());
  EXPECT_EQ(preview.cols, Options().preview_px);
  cv::Mat grey;
  cv::cvtColor(preview, grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(grey < 250), preview.total() / 4);
}

// The colour steps across the finest tiles' edges, as a viewer shows them:
// at each vertex two tiles share, each tile's atlas sampled at the vertex's
// texture coordinate (mean over the tile's faces there, away from the
// pattern's edges), the mean |difference| of B, G, R.
std::vector<double> TileEdgeSteps(const fs::path& out) {
  const ProductFiles p = Workspace(out).Products();
  const nlohmann::json index = nlohmann::json::parse(ReadTextFile(p.TilesIndex()));
  const Eigen::Vector3d offset = Offset(out);
  std::map<std::pair<long, long>, std::vector<cv::Vec3d>> colours;  // position (0.1 mm) -> a colour per tile
  for (const auto& tile : index["levels"].back()["tiles"]) {
    const fs::path obj = p.Tiles() / tile["file"].get<std::string>();
    const cv::Mat atlas = cv::imread(fs::path(obj).replace_extension(".png").string());
    Mesh m;
    m.request_halfedge_texcoords2D();
    OpenMesh::IO::Options options = OpenMesh::IO::Options::FaceTexCoord;
    EXPECT_TRUE(OpenMesh::IO::read_mesh(m, obj.string(), options));
    std::map<std::pair<long, long>, std::pair<cv::Vec3d, int>> here;
    for (const Mesh::HalfedgeHandle h : m.halfedges()) {
      if (m.is_boundary(h)) continue;
      const Mesh::Point& q = m.point(m.to_vertex_handle(h));
      if (PatternEdgeDistance(q[0] + offset.x(), q[1] + offset.y()) < 0.03) continue;
      const Mesh::TexCoord2D t = m.texcoord2D(h);
      const cv::Vec3f c = BilinearBgr(atlas, t[0] * atlas.cols - 0.5, (1 - t[1]) * atlas.rows - 0.5);
      auto& [sum, n] = here[{std::lround(q[0] * 1e4), std::lround(q[1] * 1e4)}];
      sum += cv::Vec3d(c[0], c[1], c[2]);
      ++n;
    }
    for (const auto& [key, sum_n] : here) colours[key].push_back(sum_n.first / sum_n.second);
  }
  std::vector<double> steps;
  for (const auto& [key, c] : colours) {
    if (c.size() == 2) steps.push_back((std::abs(c[0][0] - c[1][0]) + std::abs(c[0][1] - c[1][1]) + std::abs(c[0][2] - c[1][2])) / 3);
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

TEST(Mesh, TileEdgesAreLevelledToTheirNeighbours) {
  // Each view 0.75..1.3 times as bright as the pattern: tiles textured from
  // different views meet with a step unless levelled together.
  const fs::path out = MakeWorkspace("Mesh.TileSeams");
  for (int k = 0; k < 12; ++k) {
    const fs::path file = out / "images" / ("view" + std::to_string(k) + ".png");
    cv::Mat image = cv::imread(file.string());
    ASSERT_FALSE(image.empty()) << file;
    image.convertTo(image, -1, 0.75 + 0.05 * k);
    cv::imwrite(file.string(), image);
  }
  MeshOptions o = Options();
  o.lod_tile_cells = 64;  // 20 tiles at the finest level
  o.level_seams = false;
  const MeshSummary alone = RunMesh(o, Workspace(out));
  const std::vector<double> before = TileEdgeSteps(out);
  o.level_seams = true;
  const MeshSummary levelled = RunMesh(o, Workspace(out));
  const std::vector<double> after = TileEdgeSteps(out);
  ASSERT_GT(before.size(), 40u);
  ASSERT_GT(after.size(), 40u);
  const double before_p90 = before[before.size() * 9 / 10], after_p90 = after[after.size() * 9 / 10];
  // (Measured: 90th percentile 14.2 grey levels unlevelled, 0.33 levelled,
  // at 59 shared vertices away from the pattern's edges; the stage's own
  // figures, at all 236: 18.6 and 0.6.)
  EXPECT_GT(before_p90, 8) << "the views' gains show";
  EXPECT_LT(after_p90, 0.3 * before_p90) << before_p90;
  // The stage's own figures say the same.
  EXPECT_GT(levelled.tile_seam_vertices, 200);
  EXPECT_GT(alone.tile_seam_step_levelled_p90, 8);
  EXPECT_LT(levelled.tile_seam_step_levelled_p90, 0.3 * alone.tile_seam_step_levelled_p90);
}

// The full-3-D surface (surface: points) over the rolling seafloor and a
// plate 0.45..0.55 m above it (an overhang no height field holds), from
// constructed dense clouds: the ground and the plate's top seen from the
// nadir cameras, its underside from a camera below it looking up.
constexpr double kPlateX0 = 2.0, kPlateX1 = 3.2, kPlateY0 = 1.2, kPlateY1 = 2.4;  // from (kX0, kY0 - 4 m)
double PlateBottom(double x, double y) { return Surface(x, y) + 0.45; }
double PlateTop(double x, double y) { return Surface(x, y) + 0.55; }
bool UnderPlate(double x, double y) {
  const double u = x - kX0, v = y - (kY0 - kHeight * kCell);
  return u >= kPlateX0 && u <= kPlateX1 && v >= kPlateY0 && v <= kPlateY1;
}

fs::path MakePointsWorkspace(const std::string& name) {
  const fs::path out = MakeWorkspace(name);
  const Workspace w(out);
  const MissionInfo info = ReadMissionInfo(w.Ingest().MissionInfo().string());
  // A 13th camera 0.1 m above the ground under the plate's centre, looking up.
  std::vector<PosePrior> poses = ReadPosePriors(w.Optimize().Poses().string());
  std::vector<ImagePair> pairs = ReadImageList(w.Ingest().Images().string());
  const LocalNedFrame frame(info.origin);
  const double px = kX0 + 0.5 * (kPlateX0 + kPlateX1), py = kY0 - kHeight * kCell + 0.5 * (kPlateY0 + kPlateY1);
  PosePrior below = poses.back();
  below.index = static_cast<int>(poses.size());
  below.time_s = below.index;
  const Eigen::Vector2d ll = UtmToGeodetic({px, py}, info.utm);
  below.position_ned_m = frame.ToNed({ll.x(), ll.y(), Surface(px, py) + 0.1});
  below.rpy_rad = Eigen::Vector3d(M_PI, 0, M_PI / 2);
  poses.push_back(below);
  ImagePair pair = pairs.back();
  pair.index = below.index;
  pairs.push_back(pair);
  WritePosePriors(poses, w.Optimize().Poses().string());
  WriteImageList(pairs, w.Ingest().Images().string());
  // The clouds (1 cm spacing, 2 mm noise); each point's pair: the camera above it, or the one below.
  std::vector<Eigen::Vector2d> above;
  for (int k = 0; k < 12; ++k) {
    const GeodeticPoint g = frame.ToGeodetic(poses[k].position_ned_m);
    above.push_back(GeodeticToUtm(g.latitude_deg, g.longitude_deg, info.utm));
  }
  DenseCloud cloud;
  cloud.offset_m = Eigen::Vector3d(576000, 5230000, 0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.002);
  auto add = [&](double x, double y, double z, int pair_index) {
    cloud.xyz.emplace_back(static_cast<float>(x - cloud.offset_m.x()), static_cast<float>(y - cloud.offset_m.y()),
                           static_cast<float>(z + noise(rng)));
    cloud.rgb.push_back({128, 128, 128});
    cloud.sigma_m.push_back(0.004f);
    cloud.sigma_pose_m.push_back(0.001f);
    cloud.pair.push_back(pair_index);
  };
  auto nearest_above = [&](double x, double y) {
    int best = 0;
    for (int k = 1; k < 12; ++k) {
      if ((above[k] - Eigen::Vector2d(x, y)).norm() < (above[best] - Eigen::Vector2d(x, y)).norm()) best = k;
    }
    return best;
  };
  for (double u = 0.005; u < kWidth * kCell; u += 0.01) {
    for (double v = 0.005; v < kHeight * kCell; v += 0.01) {
      const double x = kX0 + u, y = kY0 - kHeight * kCell + v;
      add(x, y, Surface(x, y), nearest_above(x, y));
      if (UnderPlate(x, y)) {
        add(x, y, PlateTop(x, y), nearest_above(x, y));
        add(x, y, PlateBottom(x, y), below.index);
      }
    }
  }
  fs::create_directories(w.Dense().dir);
  WriteDenseCloud(cloud, {{"chunk", 0}, {"epsg", kEpsg}}, w.Dense().Cloud(0).string(), w.Dense().CloudInfo(0).string());
  WriteFileAtomic(w.Dense().Manifest(), nlohmann::json({{"stage", "dense"}, {"summary", {{"chunks", 1}}}}).dump());
  return out;
}

// Distance from a point to the constructed scene: the ground (vertically)
// or the plate's surface (a box 0.45..0.55 m above the ground, in (east,
// north, height above the ground)).
double SceneDistance(double x, double y, double z) {
  const double h = z - Surface(x, y);
  const double u = x - kX0, v = y - (kY0 - kHeight * kCell);
  const double dx = std::max({kPlateX0 - u, 0.0, u - kPlateX1}), dy = std::max({kPlateY0 - v, 0.0, v - kPlateY1});
  const double dh = std::max({0.45 - h, 0.0, h - 0.55});
  double plate = std::sqrt(dx * dx + dy * dy + dh * dh);
  if (plate == 0) plate = std::min({u - kPlateX0, kPlateX1 - u, v - kPlateY0, kPlateY1 - v, h - 0.45, 0.55 - h});
  return std::min(std::abs(h), plate);
}

TEST(Mesh, PointSurfaceHoldsAnOverhangTrimmedToThePoints) {
  const fs::path out = MakePointsWorkspace("Mesh.Points");
  MeshOptions o = Options();
  o.surface = "points";
  o.lod_tile_cells = 128;
  o.tile_cells = 128;  // 2.56 m: the plate straddles build tiles
  const MeshSummary s = RunMesh(o, Workspace(out));
  EXPECT_GT(s.tiles, 2);
  const Mesh m = ReadMesh(out);
  EXPECT_EQ(static_cast<long>(m.n_faces()), s.faces);
  const Eigen::Vector3d offset = Offset(out);
  // Every vertex near the scene: away from the plate's rim (its unseen
  // sides, which Poisson rounds) within a few millimetres (2 mm noise), at
  // the rim within 3 cm, and all within the trim (4 cm) of a point.
  // (Untrimmed, Poisson's surface is closed: a blob about the survey.)
  std::vector<double> d, rim;
  for (const Mesh::VertexHandle v : m.vertices()) {
    const Mesh::Point& p = m.point(v);
    const double x = p[0] + offset.x(), y = p[1] + offset.y();
    const double u = x - kX0, w = y - (kY0 - kHeight * kCell);
    const bool at_rim = std::min({std::abs(u - kPlateX0), std::abs(u - kPlateX1), std::abs(w - kPlateY0),
                                  std::abs(w - kPlateY1)}) < 0.08 &&
                        p[2] - Surface(x, y) > 0.2;
    (at_rim ? rim : d).push_back(SceneDistance(x, y, p[2]));
  }
  std::sort(d.begin(), d.end());
  std::sort(rim.begin(), rim.end());
  ASSERT_FALSE(d.empty());
  ASSERT_FALSE(rim.empty());
  EXPECT_LT(d[d.size() * 95 / 100], 0.005) << "p95";
  EXPECT_LT(d.back(), 0.045) << "max";
  EXPECT_LT(rim.back(), 0.03) << "rim max";
  // The overhang: under the plate the mesh has three layers (ground, the
  // plate's underside facing down, its top facing up) over most of it.
  Mesh n = m;
  n.request_face_normals();
  n.update_face_normals();
  double ground = 0, underside = 0, top = 0, plate_area = (kPlateX1 - kPlateX0) * (kPlateY1 - kPlateY0);
  for (const Mesh::FaceHandle f : n.faces()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Mesh::VertexHandle v : n.fv_range(f)) {
      const Mesh::Point& p = n.point(v);
      c += Eigen::Vector3d(p[0] + offset.x(), p[1] + offset.y(), p[2]) / 3;
    }
    if (!UnderPlate(c.x(), c.y())) continue;
    const double area = n.calc_face_area(f) * std::abs(n.normal(f)[2]);  // horizontal projection
    const double nz = n.normal(f)[2];
    if (std::abs(c.z() - Surface(c.x(), c.y())) < 0.02 && nz > 0.5) ground += area;
    if (std::abs(c.z() - PlateBottom(c.x(), c.y())) < 0.02 && nz < -0.5) underside += area;
    if (std::abs(c.z() - PlateTop(c.x(), c.y())) < 0.02 && nz > 0.5) top += area;
  }
  EXPECT_GT(ground, 0.9 * plate_area) << ground;
  EXPECT_GT(underside, 0.9 * plate_area) << underside;
  EXPECT_GT(top, 0.9 * plate_area) << top;
  // The textured OBJ and the levels of detail follow.
  // (The ground under the plate and most of its underside no camera sees.)
  EXPECT_GT(s.textured_faces, 0.8 * s.faces) << s.textured_faces << " of " << s.faces;
  EXPECT_GE(s.lod_levels, 2);
}

// Ground (20 x 20 cells over 2 m) and, optionally, a plate 1 m above it over
// east 0.2..0.8 m; view 0 is nearer and would see the face at the origin
// through the plate, view 1 sees it past the plate.
std::vector<int> ViewsOfTheOrigin(bool plate) {
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  auto quad = [&](int a, int b, int c, int d) {  // a (n, e), b (n, e+), c (n+, e), d (n+, e+): faces up
    f.push_back({a, b, c});
    f.push_back({c, b, d});
  };
  constexpr int kN = 20;
  for (int i = 0; i <= kN; ++i)
    for (int j = 0; j <= kN; ++j) v.emplace_back(-1 + 2.0 * i / kN, -1 + 2.0 * j / kN, 0);
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < kN; ++j) quad(i * (kN + 1) + j, i * (kN + 1) + j + 1, (i + 1) * (kN + 1) + j, (i + 1) * (kN + 1) + j + 1);
  const int target = 2 * (kN / 2 * kN + kN / 2);  // the first face of the cell at the origin
  if (plate) {
    const int base = static_cast<int>(v.size());
    for (const double n : {-1.0, 1.0})
      for (const double e : {0.2, 0.8}) v.emplace_back(n, e, -1);
    quad(base, base + 1, base + 2, base + 3);
  }
  const fs::path dir = testing::FreshDir(plate ? "MeshTexture.Plate" : "MeshTexture.NoPlate");
  const PinholeCamera cam = TestCamera();
  std::vector<CameraView> views;
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0, 1.25, -2.5), Eigen::Vector3d(0, -2, -4)}) {
    const Eigen::Vector3d z = (-eye).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitX().cross(z).normalized();
    Eigen::Matrix3d r;
    r.row(0) = x;
    r.row(1) = z.cross(x);
    r.row(2) = z;
    cv::Mat image(cam.height, cam.width, CV_8UC3);
    cv::randu(image, 0, 255);
    const fs::path file = dir / ("view" + std::to_string(views.size()) + ".png");
    cv::imwrite(file.string(), image);
    views.push_back({Rigid3(r, -r * eye), eye, file.string()});
  }
  const mesh::TextureResult t = mesh::TextureFaces(v, f, cam, views, mesh::TextureSettings{});
  return {t.face_view[target], t.face_view[target + 1]};
}

TEST(MeshTexture, AFaceHiddenFromTheBestViewTakesAnotherView) {
  EXPECT_EQ(ViewsOfTheOrigin(false), std::vector<int>({0, 0}));
  EXPECT_EQ(ViewsOfTheOrigin(true), std::vector<int>({1, 1}));
}

// The products' bytes (the PLY, the OBJ and its materials, the preview, the
// tiles' index and every tile's files), by name.
std::map<std::string, std::string> ProductBytes(const fs::path& out) {
  std::map<std::string, std::string> bytes;
  const ProductFiles p = Workspace(out).Products();
  for (const fs::path& f : {p.Mesh(), p.MeshObj(), p.MeshMtl(), p.MeshPreview(), p.MeshGeoref()}) {
    bytes[f.filename().string()] = ReadTextFile(f);
  }
  for (const auto& e : fs::recursive_directory_iterator(p.Tiles())) {
    if (e.is_regular_file()) bytes[fs::relative(e.path(), p.dir).string()] = ReadTextFile(e.path());
  }
  return bytes;
}

// The stage's steps as the workflow's jobs run them: the plan, each build
// tile on its own (here in reverse order), the merge.
void RunMeshSteps(const MeshOptions& o, const fs::path& out) {
  const std::vector<std::string> tiles = RunMeshPlan(o, Workspace(out));
  for (auto it = tiles.rbegin(); it != tiles.rend(); ++it) RunMeshTile(o, Workspace(out), *it);
  MergeMesh(o, Workspace(out));
}

TEST(Mesh, StepsAsWorkflowJobsGiveTheSameProducts) {
  for (const std::string surface : {"dem", "points"}) {
    const fs::path out = surface == "dem" ? MakeWorkspace("Mesh.Steps", [](int c, int r) { return std::hypot(c - 140, r - 90) < 12; })
                                          : MakePointsWorkspace("Mesh.StepsPoints");
    MeshOptions o = Options();
    o.surface = surface;
    o.lod_tile_cells = 64;
    o.tile_cells = 128;
    o.max_error_m = 0.004;
    RunMesh(o, Workspace(out));
    const std::map<std::string, std::string> alone = ProductBytes(out);
    RunMeshSteps(o, Workspace(out).root());
    const std::map<std::string, std::string> steps = ProductBytes(out);
    EXPECT_GT(alone.size(), 8u);
    ASSERT_EQ(alone.size(), steps.size()) << surface;
    for (const auto& [name, bytes] : alone) {
      ASSERT_TRUE(steps.count(name)) << surface << ": " << name;
      EXPECT_TRUE(bytes == steps.at(name)) << surface << ": " << name << " differs";
    }
    if (surface != "dem") continue;
    // A build tile whose job did not finish, or whose file was cut short, is named.
    const fs::path tile = Workspace(out).Mesh().Tile("1_0");
    ASSERT_TRUE(fs::exists(tile));
    fs::resize_file(tile, fs::file_size(tile) - 5);
    testing::ExpectErrorAt([&] { MergeMesh(o, Workspace(out)); }, "1_0.patch", "do not hold");
    fs::remove(tile);
    testing::ExpectErrorAt([&] { MergeMesh(o, Workspace(out)); }, "1_0.patch", "did not finish");
    // A plan for other build tiles is refused.
    o.tile_cells = 256;
    testing::ExpectErrorAt([&] { RunMeshTile(o, Workspace(out), "0_0"); }, "plan.json", "rerun seamap mesh --plan");
  }
}

TEST(Mesh, BadInputIsRefusedWithTheReason) {
  {
    const fs::path out = MakeWorkspace("Mesh.NoDem");
    fs::remove(Workspace(out).Products().Dem());
    testing::ExpectErrorAt([&] { RunMesh(Options(), Workspace(out)); }, "dem.tif", "run seamap dem first");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.Empty", [](int, int) { return true; });
    testing::ExpectErrorAt([&] { RunMesh(Options(), Workspace(out)); }, "dem.tif", "empty");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoCrs", nullptr, 0);
    EXPECT_THROW(RunMesh(Options(), Workspace(out)), InputError);
    EXPECT_FALSE(fs::exists(Workspace(out).Products().Mesh()));
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoImage");
    fs::remove(out / "images" / "view5.png");
    testing::ExpectErrorAt([&] { RunMesh(Options(), Workspace(out)); }, "view5.png", "cannot read the image");
    EXPECT_FALSE(fs::exists(Workspace(out).Products().Mesh()));
    EXPECT_FALSE(fs::exists(Workspace(out).Products().MeshObj()));
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoPoses");
    fs::remove(Workspace(out).Optimize().Poses());
    testing::ExpectErrorAt([&] { RunMesh(Options(), Workspace(out)); }, "poses.csv", "");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoOrtho");
    testing::ExpectErrorAt([&] { RunMesh(MeshOptions{}, Workspace(out)); }, "manifest.json", "run seamap ortho first");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoClouds");
    MeshOptions o = Options();
    o.surface = "points";
    testing::ExpectErrorAt([&] { RunMesh(o, Workspace(out)); }, "manifest.json", "run seamap dense first");
    EXPECT_FALSE(fs::exists(Workspace(out).Products().Mesh()));
  }
  std::string why;
  EXPECT_TRUE(MeshOptions{}.Check(&why)) << why;
  MeshOptions bad;
  bad.tile_cells = 8;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("tile_cells"), std::string::npos);
  bad = MeshOptions{};
  bad.max_error_sigma = 0;
  EXPECT_FALSE(bad.Check(&why));
  bad = MeshOptions{};
  bad.max_normal_change_deg = 0;
  EXPECT_FALSE(bad.Check(&why));
  bad = MeshOptions{};
  bad.max_error_m = -1;
  EXPECT_FALSE(bad.Check(&why));
  bad = MeshOptions{};
  bad.texel_scale = 1.5;
  EXPECT_FALSE(bad.Check(&why));
  bad = MeshOptions{};
  bad.colour_correction = "auto";
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("colour_correction"), std::string::npos);
  bad = MeshOptions{};
  bad.surface = "mesh";
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("surface"), std::string::npos);
  bad = MeshOptions{};
  bad.poisson_depth = 3;
  EXPECT_FALSE(bad.Check(&why));
  bad = MeshOptions{};
  bad.points_trim_m = -1;
  EXPECT_FALSE(bad.Check(&why));
}

}  // namespace
}  // namespace seamap
