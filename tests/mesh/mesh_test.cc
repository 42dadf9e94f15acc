// seamap mesh on constructed DEMs: the decimation's error bound on an
// analytic surface, the georeferencing (offset, CRS) read back, the PLY
// through OpenMesh's and PCL's readers, a tiled mesh against an untiled one,
// and bad input.
#include <cmath>
#include <cstring>
#include <functional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <pcl/PolygonMesh.h>
#include <pcl/io/ply_io.h>

#include "seamap/core/error.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/raster.h"
#include "seamap/mesh/mesh.h"
#include "support/test_support.h"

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

// A georeferenced workspace whose DEM is `height` over the grid (NaN where
// `hole` holds), sigma 5 mm.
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
  MeshOptions o;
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
  const MeshSummary d = RunMesh(MeshOptions{}, Workspace(out));
  EXPECT_NEAR(d.max_error_m, 0.0075, 1e-6);
  EXPECT_LT(d.faces, s.faces);
}

TEST(Mesh, GeoreferencingOffsetAndCrsRoundTrip) {
  const fs::path out = MakeWorkspace("Mesh.Georef");
  RunMesh(MeshOptions{}, Workspace(out));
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
  MeshOptions o;
  o.max_error_m = 0.004;
  o.tile_cells = 4096;
  const MeshSummary one = RunMesh(o, Workspace(out));
  const cv::Mat z_one = Rasterize(ReadMesh(out), Offset(out));
  o.tile_cells = 100;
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
  // for small tiles (measured: 8 188 against 4 272 with 100-cell tiles;
  // 512-cell tiles are the default).
  EXPECT_LT(tiled.faces, 3 * one.faces) << one.faces;
}

TEST(Mesh, BadInputIsRefusedWithTheReason) {
  {
    const fs::path out = MakeWorkspace("Mesh.NoDem");
    fs::remove(Workspace(out).Products().Dem());
    testing::ExpectErrorAt([&] { RunMesh(MeshOptions{}, Workspace(out)); }, "dem.tif", "run seamap dem first");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.Empty", [](int, int) { return true; });
    testing::ExpectErrorAt([&] { RunMesh(MeshOptions{}, Workspace(out)); }, "dem.tif", "empty");
  }
  {
    const fs::path out = MakeWorkspace("Mesh.NoCrs", nullptr, 0);
    EXPECT_THROW(RunMesh(MeshOptions{}, Workspace(out)), InputError);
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
}

}  // namespace
}  // namespace seamap
