#include "mesh_metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "seamap/core/error.h"
#include "seamap/geo/raster.h"

namespace seamap {
namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

nlohmann::json Stats(std::vector<double> d) {
  if (d.empty()) return nullptr;
  double sum = 0, sum2 = 0;
  for (const double e : d) {
    sum += e;
    sum2 += e * e;
  }
  std::vector<double> a(d.size());
  std::transform(d.begin(), d.end(), a.begin(), [](double e) { return std::abs(e); });
  std::sort(a.begin(), a.end());
  return {{"count", d.size()},
          {"bias_m", sum / d.size()},
          {"rms_m", std::sqrt(sum2 / d.size())},
          {"median_abs_m", a[a.size() / 2]},
          {"p95_abs_m", a[std::min(a.size() - 1, a.size() * 95 / 100)]}};
}

}  // namespace

// Faces of the OBJ with a texture, by count and by area.
nlohmann::json TextureCompleteness(const fs::path& obj) {
  if (!fs::exists(obj)) return nullptr;
  Mesh mesh;
  mesh.request_halfedge_texcoords2D();
  OpenMesh::IO::Options options = OpenMesh::IO::Options::FaceTexCoord;
  if (!OpenMesh::IO::read_mesh(mesh, obj.string(), options) || !options.check(OpenMesh::IO::Options::FaceTexCoord)) {
    throw IoError(obj.string(), "cannot read the textured mesh (expected texture coordinates)");
  }
  long textured = 0;
  double area = 0, textured_area = 0;
  for (const Mesh::FaceHandle f : mesh.faces()) {
    std::vector<Mesh::TexCoord2D> t;
    std::vector<Mesh::Point> p;
    for (const Mesh::HalfedgeHandle h : mesh.fh_range(f)) {
      t.push_back(mesh.texcoord2D(h));
      p.push_back(mesh.point(mesh.to_vertex_handle(h)));
    }
    const double a = 0.5 * ((p[1] - p[0]) % (p[2] - p[0])).norm();
    const double uv = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]);
    area += a;
    if (uv != 0) {
      ++textured;
      textured_area += a;
    }
  }
  return {{"faces", mesh.n_faces()},
          {"textured_faces", textured},
          {"textured_fraction", mesh.n_faces() ? double(textured) / mesh.n_faces() : 0.0},
          {"textured_area_fraction", area > 0 ? textured_area / area : 0.0}};
}

nlohmann::json MeshMetrics(const fs::path& mesh_path, const fs::path& georef, const fs::path& obj,
                           const fs::path& truth_path, double dx, double dy) {
  Mesh mesh;
  if (!OpenMesh::IO::read_mesh(mesh, mesh_path.string())) throw IoError(mesh_path.string(), "cannot read the mesh");
  const nlohmann::json g = nlohmann::json::parse(ReadTextFile(georef));
  if (!g.contains("offset_m")) throw FormatError(georef.string(), "expected offset_m");
  const double ox = g["offset_m"][0].get<double>(), oy = g["offset_m"][1].get<double>(),
               oz = g["offset_m"][2].get<double>();
  const GeoRaster truth = ReadGeoTiff(truth_path.string());
  // Samples: the vertices, then the face centroids (where decimation errs most).
  std::vector<Eigen::Vector3d> samples;
  for (const Mesh::VertexHandle v : mesh.vertices()) {
    const Mesh::Point& p = mesh.point(v);
    samples.emplace_back(p[0] + ox, p[1] + oy, p[2] + oz);
  }
  for (const Mesh::FaceHandle f : mesh.faces()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Mesh::VertexHandle v : mesh.fv_range(f)) {
      const Mesh::Point& p = mesh.point(v);
      c += Eigen::Vector3d(p[0] + ox, p[1] + oy, p[2] + oz) / 3.0;
    }
    samples.push_back(c);
  }
  auto distances = [&](double sx, double sy) {
    std::vector<double> d;
    const double h = truth.cell_size_m;
    for (const Eigen::Vector3d& s : samples) {
      const double x = s.x() + sx, y = s.y() + sy;
      const double t = truth.Sample(0, x, y);
      const double gx = (truth.Sample(0, x + h, y) - truth.Sample(0, x - h, y)) / (2 * h);
      const double gy = (truth.Sample(0, x, y + h) - truth.Sample(0, x, y - h)) / (2 * h);
      if (std::isnan(t) || std::isnan(gx) || std::isnan(gy)) continue;
      d.push_back((s.z() - t) / std::sqrt(1 + gx * gx + gy * gy));
    }
    return d;
  };
  return {{"vertices", mesh.n_vertices()},
          {"faces", mesh.n_faces()},
          {"samples", "vertices and face centroids; distance along the true surface's normal"},
          {"raw", Stats(distances(0, 0))},
          {"horizontal_shift_m", {dx, dy}},
          {"aligned", Stats(distances(dx, dy))},
          {"texture", TextureCompleteness(obj)}};
}

}  // namespace seamap
