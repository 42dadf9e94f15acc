#include "points_surface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/poisson.h>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/progress.h"
#include "seamap/formats/dense_cloud.h"

namespace seamap::mesh {
namespace {

struct Points {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<float> sigma;
  std::vector<int32_t> pair;
};

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3f>& xyz, const std::vector<int>& which) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->resize(which.size());
  for (size_t i = 0; i < which.size(); ++i) (*c)[i].getVector3fMap() = xyz[static_cast<size_t>(which[i])];
  return c;
}

// The members of `which` PCL keeps at one per voxel (the point nearest the
// voxel's centre). (PCL 1.13's UniformSampling indexes voxels with an int:
// a set whose box holds more voxels than that is split along its longest
// side first.)
std::vector<int> Thin(const std::vector<Eigen::Vector3f>& xyz, const std::vector<int>& which, double voxel) {
  if (which.empty()) return {};
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (const int i : which) lo = lo.cwiseMin(xyz[i]), hi = hi.cwiseMax(xyz[i]);
  const Eigen::Vector3d cells = ((hi - lo).cast<double>() / voxel).array() + 2;
  if (cells.prod() > 1e9) {
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const float middle = 0.5f * (lo[axis] + hi[axis]);
    std::vector<int> low, high;
    for (const int i : which) (xyz[i][axis] < middle ? low : high).push_back(i);
    if (!low.empty() && !high.empty()) {
      std::vector<int> kept = Thin(xyz, low, voxel);
      const std::vector<int> more = Thin(xyz, high, voxel);
      kept.insert(kept.end(), more.begin(), more.end());
      std::sort(kept.begin(), kept.end());
      return kept;
    }
  }
  pcl::UniformSampling<pcl::PointXYZ> thin(true);
  thin.setInputCloud(ToPcl(xyz, which));
  thin.setRadiusSearch(voxel);
  pcl::PointCloud<pcl::PointXYZ> unused;
  thin.filter(unused);
  std::vector<char> removed(which.size(), 0);
  for (const int i : *thin.getRemovedIndices()) removed[static_cast<size_t>(i)] = 1;
  std::vector<int> kept;
  for (size_t i = 0; i < which.size(); ++i) {
    if (!removed[i]) kept.push_back(which[i]);
  }
  return kept;
}

// PCL's Poisson (PoissonRecon 4) prints its marching cubes' diagnostics
// ("Vertex pair not in list") on stdout with printf: silenced while it runs
// (seamap logs on stderr).
class StdoutSilenced {
 public:
  StdoutSilenced() {
    std::fflush(stdout);
    saved_ = dup(STDOUT_FILENO);
    const int null = open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) dup2(null, STDOUT_FILENO);
    if (null >= 0) close(null);
  }
  ~StdoutSilenced() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      dup2(saved_, STDOUT_FILENO);
      close(saved_);
    }
  }
  StdoutSilenced(const StdoutSilenced&) = delete;
  StdoutSilenced& operator=(const StdoutSilenced&) = delete;

 private:
  int saved_ = -1;
};

}  // namespace

PointSurfaceStats BuildPointSurface(const std::vector<fs::path>& clouds, const std::vector<fs::path>& cloud_infos,
                                    const Eigen::Vector3d& offset, const std::vector<Eigen::Vector3d>& pair_centres,
                                    const PointSurfaceSettings& s, Mesh* out, OpenMesh::VPropHandleT<float> sigma) {
  PointSurfaceStats stats;
  // 1. The clouds, each thinned to one point per voxel.
  Points pts;
  for (size_t k = 0; k < clouds.size(); ++k) {
    const DenseCloud c = ReadDenseCloud(clouds[k].string(), cloud_infos[k].string());
    stats.points_read += static_cast<long>(c.size());
    const Eigen::Vector3f shift = (c.offset_m - offset).cast<float>();
    std::vector<Eigen::Vector3f> xyz(c.size());
    std::vector<int> all(c.size());
    for (size_t i = 0; i < c.size(); ++i) xyz[i] = c.xyz[i] + shift, all[i] = static_cast<int>(i);
    for (const int i : Thin(xyz, all, s.voxel_m)) {
      if (c.pair[i] < 0 || c.pair[i] >= static_cast<int>(pair_centres.size())) {
        throw FormatError(clouds[k].string(), fmt::format("point {}: pair {} is not in the image list ({} pairs)", i,
                                                          c.pair[i], pair_centres.size()));
      }
      pts.xyz.push_back(xyz[i]);
      pts.rgb.push_back(c.rgb[i]);
      pts.sigma.push_back(c.sigma_m[i]);
      pts.pair.push_back(c.pair[i]);
    }
  }
  if (pts.xyz.empty()) throw InputError(clouds.empty() ? "work/dense" : clouds[0].string(), 0, "no dense points to mesh");

  // 2. Tiles: the points within the tile and a margin, thinned again (the
  // clouds overlap), with normals facing their cameras; Poisson; trimmed to
  // the points and cropped to the tile.
  Eigen::Vector2f lo(1e30f, 1e30f), hi(-1e30f, -1e30f);
  for (const Eigen::Vector3f& p : pts.xyz) lo = lo.cwiseMin(p.head<2>()), hi = hi.cwiseMax(p.head<2>());
  const double t = s.tile_m, margin = 0.1 * t + 4 * s.voxel_m;
  const int nx = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / t))),
            ny = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / t)));
  std::map<std::pair<int, int>, std::vector<int>> members;  // tile -> points within it and its margin
  for (size_t i = 0; i < pts.xyz.size(); ++i) {
    const Eigen::Vector3f& p = pts.xyz[i];
    const int i0 = std::max(0, static_cast<int>(std::floor((p.x() - lo.x() - margin) / t)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((p.x() - lo.x() + margin) / t)));
    const int j0 = std::max(0, static_cast<int>(std::floor((p.y() - lo.y() - margin) / t)));
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor((p.y() - lo.y() + margin) / t)));
    for (int a = i0; a <= i1; ++a)
      for (int b = j0; b <= j1; ++b) members[{a, b}].push_back(static_cast<int>(i));
  }
  Progress progress("mesh point tiles", static_cast<int64_t>(members.size()));
  for (auto& [key, which_all] : members) {
    progress.Tick();
    const std::vector<int> which = Thin(pts.xyz, which_all, s.voxel_m);
    std::vector<int>().swap(which_all);
    const Eigen::Vector2f core_lo = lo + Eigen::Vector2f(key.first * t, key.second * t);
    const Eigen::Vector2f core_hi = core_lo + Eigen::Vector2f(t, t);
    bool any_in_core = false;
    for (const int i : which) {
      const Eigen::Vector2f q = pts.xyz[i].head<2>();
      any_in_core = any_in_core || (q.x() >= core_lo.x() && q.y() >= core_lo.y() && q.x() < core_hi.x() && q.y() < core_hi.y());
    }
    if (which.size() < 16 || !any_in_core) continue;
    ++stats.tiles;
    stats.points_used += static_cast<long>(which.size());
    const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = ToPcl(pts.xyz, which);
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(cloud);
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimate(s.threads);
    estimate.setInputCloud(cloud);
    estimate.setSearchMethod(tree);
    estimate.setKSearch(16);
    pcl::PointCloud<pcl::Normal> normals;
    estimate.compute(normals);
    pcl::PointCloud<pcl::PointNormal>::Ptr oriented(new pcl::PointCloud<pcl::PointNormal>);
    for (size_t q = 0; q < which.size(); ++q) {
      Eigen::Vector3f n = normals[q].getNormalVector3fMap();
      if (!n.allFinite() || n.norm() < 0.5f) continue;
      const Eigen::Vector3f p = pts.xyz[which[q]];
      if (n.dot(pair_centres[pts.pair[which[q]]].cast<float>() - p) < 0) n = -n;
      pcl::PointNormal pn;
      pn.getVector3fMap() = p;
      pn.getNormalVector3fMap() = n;
      oriented->push_back(pn);
    }
    if (oriented->size() < 16) continue;
    float extent = 0;
    {
      Eigen::Vector3f a = Eigen::Vector3f::Constant(1e30f), b = -a;
      for (const pcl::PointNormal& p : *oriented) a = a.cwiseMin(p.getVector3fMap()), b = b.cwiseMax(p.getVector3fMap());
      extent = (b - a).maxCoeff();
    }
    pcl::Poisson<pcl::PointNormal> poisson;
    // Octree nodes of about two voxels (Poisson's cube is 1.25 times the
    // points' extent), at least 4 points each: stereo noise is averaged.
    const int depth =
        s.depth > 0 ? s.depth : std::clamp(static_cast<int>(std::ceil(std::log2(1.25 * extent / (2 * s.voxel_m)))), 5, 12);
    poisson.setDepth(depth);
    poisson.setSamplesPerNode(12);
    poisson.setThreads(s.threads);
    poisson.setInputCloud(oriented);
    pcl::PointCloud<pcl::PointNormal> surface;
    std::vector<pcl::Vertices> polygons;
    {
      const StdoutSilenced quiet;
      poisson.reconstruct(surface, polygons);
    }
    stats.poisson_faces += static_cast<long>(polygons.size());
    // Vertices within trim_m of a point; their colour and sigma the nearest point's.
    std::vector<int> nearest(surface.size(), -1);
    {
      pcl::Indices k(1);
      std::vector<float> d2(1);
      for (size_t v = 0; v < surface.size(); ++v) {
        pcl::PointXYZ q;
        q.getVector3fMap() = surface[v].getVector3fMap();
        if (tree->nearestKSearch(q, 1, k, d2) == 1 && d2[0] <= s.trim_m * s.trim_m) nearest[v] = which[k[0]];
      }
    }
    Mesh m;
    m.request_vertex_colors();
    OpenMesh::VPropHandleT<float> tile_sigma;
    m.add_property(tile_sigma);
    std::vector<Mesh::VertexHandle> handle(surface.size());
    for (const pcl::Vertices& poly : polygons) {
      if (poly.vertices.size() != 3) continue;
      bool keep = true;
      Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
      for (const auto v : poly.vertices) {
        keep = keep && nearest[v] >= 0;
        centroid += surface[v].getVector3fMap() / 3;
      }
      if (!keep) {
        ++stats.trimmed_faces;
        continue;
      }
      if (!(centroid.x() >= core_lo.x() && centroid.y() >= core_lo.y() && centroid.x() < core_hi.x() &&
            centroid.y() < core_hi.y())) {
        continue;  // (the neighbouring tile's)
      }
      ++stats.surface_faces;
      std::array<Mesh::VertexHandle, 3> c;
      for (int j = 0; j < 3; ++j) {
        const auto v = poly.vertices[j];
        if (!handle[v].is_valid()) {
          const Eigen::Vector3f p = surface[v].getVector3fMap();
          handle[v] = m.add_vertex(Mesh::Point(p.x(), p.y(), p.z()));
          const int near = nearest[v];
          m.set_color(handle[v], Mesh::Color(pts.rgb[near][0], pts.rgb[near][1], pts.rgb[near][2]));
          m.property(tile_sigma, handle[v]) = pts.sigma[near];
        }
        c[j] = handle[v];
      }
      m.add_face(c[0], c[1], c[2]);  // (a face that would make the mesh non-manifold is left out)
    }
    m.request_vertex_status();
    for (const Mesh::VertexHandle v : m.vertices()) {
      if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
    }
    Decimate(&m, s.tolerance_m, s.max_normal_change_deg, /*height_field=*/false);
    m.garbage_collection();
    std::vector<Mesh::VertexHandle> to(m.n_vertices());
    for (const Mesh::VertexHandle v : m.vertices()) {
      if (m.is_isolated(v)) continue;
      to[v.idx()] = out->add_vertex(m.point(v));
      out->set_color(to[v.idx()], m.color(v));
      out->property(sigma, to[v.idx()]) = m.property(tile_sigma, v);
    }
    for (const Mesh::FaceHandle f : m.faces()) {
      std::vector<Mesh::VertexHandle> corners;
      for (const Mesh::VertexHandle v : m.fv_range(f)) corners.push_back(to[v.idx()]);
      if (out->add_face(corners).is_valid()) ++stats.faces;
    }
  }
  progress.Finish();
  spdlog::info("mesh: surface from {} dense points ({} after thinning to {:.3f} m, in {} tiles with their margins): {} "
               "Poisson faces, {} trimmed (no point within {:.3f} m), {} in the tiles, {} after decimation",
               stats.points_read, stats.points_used, s.voxel_m, stats.tiles, stats.poisson_faces,
               stats.trimmed_faces, s.trim_m, stats.surface_faces, stats.faces);
  if (stats.faces == 0) throw InputError(clouds[0].string(), 0, "the dense points make no surface to mesh");
  return stats;
}

}  // namespace seamap::mesh
