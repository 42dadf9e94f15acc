#include "points_surface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <tuple>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/poisson.h>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/geometry/thinning.h"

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

namespace {

// A point in a tile's bucket file: x y z (float32), r g b, sigma (float32), pair (int32).
constexpr size_t kRecord = 23;

void PutRecord(const Eigen::Vector3f& xyz, const std::array<uint8_t, 3>& rgb, float sigma, int32_t pair, std::string* out) {
  char r[kRecord];
  std::memcpy(r, xyz.data(), 12);
  std::memcpy(r + 12, rgb.data(), 3);
  std::memcpy(r + 15, &sigma, 4);
  std::memcpy(r + 19, &pair, 4);
  out->append(r, kRecord);
}

}  // namespace

namespace {

// The build tiles along each axis.
std::pair<int, int> BuildTiles(const TileGrid& grid) {
  const int b = 1 << grid.build_level;
  return {(grid.nx + b - 1) / b, (grid.ny + b - 1) / b};
}

}  // namespace

fs::path PointBucket(const fs::path& dir, int bi, int bj) { return dir / fmt::format("points_{}_{}.bin", bi, bj); }

long SortPointsIntoTiles(const std::vector<fs::path>& clouds, const std::vector<fs::path>& cloud_infos,
                         const Eigen::Vector3d& offset, int pairs, const TileGrid& grid,
                         const PointSurfaceSettings& s, const fs::path& dir) {
  const std::string source = clouds.empty() ? "work/dense" : clouds[0].string();
  const auto [bx, by] = BuildTiles(grid);
  const double side = grid.tile_m * (1 << grid.build_level), margin = 0.1 * side + 4 * s.voxel_m;
  // The clouds, each thinned to one point per voxel and sorted into the
  // build tiles' bucket files (a tile and its margin).
  long read = 0, kept_total = 0;
  for (size_t k = 0; k < clouds.size(); ++k) {
    const DenseCloud c = ReadDenseCloud(clouds[k].string(), cloud_infos[k].string());
    read += static_cast<long>(c.size());
    const Eigen::Vector3f shift = (c.offset_m - offset).cast<float>();
    std::vector<Eigen::Vector3f> xyz(c.size());
    std::vector<int> all(c.size());
    for (size_t i = 0; i < c.size(); ++i) xyz[i] = c.xyz[i] + shift, all[i] = static_cast<int>(i);
    std::map<std::pair<int, int>, std::string> buffers;
    for (const int i : ThinToVoxels(xyz, all, s.voxel_m)) {
      if (c.pair[i] < 0 || c.pair[i] >= pairs) {
        throw FormatError(clouds[k].string(),
                          fmt::format("point {}: pair {} is not in the image list ({} pairs)", i, c.pair[i], pairs));
      }
      ++kept_total;
      const Eigen::Vector3f& p = xyz[i];
      const double east = p.x() - grid.origin.x(), south = grid.origin.y() - p.y();
      const int i0 = std::clamp(static_cast<int>(std::floor((east - margin) / side)), 0, bx - 1);
      const int i1 = std::clamp(static_cast<int>(std::floor((east + margin) / side)), 0, bx - 1);
      const int j0 = std::clamp(static_cast<int>(std::floor((south - margin) / side)), 0, by - 1);
      const int j1 = std::clamp(static_cast<int>(std::floor((south + margin) / side)), 0, by - 1);
      for (int a = i0; a <= i1; ++a)
        for (int bb = j0; bb <= j1; ++bb) PutRecord(p, c.rgb[i], c.sigma_m[i], c.pair[i], &buffers[{a, bb}]);
    }
    for (const auto& [key, bytes] : buffers) {
      const fs::path file = PointBucket(dir, key.first, key.second);
      std::ofstream out(file, std::ios::binary | std::ios::app);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      out.close();
      if (!out) throw IoError(file.string(), "cannot write the points' tile file");
    }
  }
  if (kept_total == 0) throw InputError(source, 0, "no dense points to mesh");
  return read;
}

PointSurface::PointSurface(const std::vector<Eigen::Vector3d>& pair_centres, const TileGrid& grid,
                           const PointSurfaceSettings& s, const fs::path& bucket_dir, bool remove_buckets)
    : centres_(pair_centres), grid_(grid), s_(s), scratch_(bucket_dir), remove_buckets_(remove_buckets) {
  std::tie(bx_, by_) = BuildTiles(grid);
}

fs::path PointSurface::Bucket(int bi, int bj) const { return PointBucket(scratch_, bi, bj); }

PointSurfaceStats PointSurface::stats() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

SurfacePatch PointSurface::Patch(int bi, int bj) {
  SurfacePatch patch;
  PointSurfaceStats st;
  // The tile's points (within its margin), thinned again (the clouds overlap).
  Points pts;
  {
    const fs::path file = Bucket(bi, bj);
    if (!fs::exists(file)) return patch;
    const std::string bytes = ReadTextFile(file);
    if (remove_buckets_) fs::remove(file);
    if (bytes.size() % kRecord != 0) {
      throw FormatError(file.string(), fmt::format("{} bytes: expected whole {}-byte point records", bytes.size(), kRecord));
    }
    const size_t n = bytes.size() / kRecord;
    pts.xyz.resize(n), pts.rgb.resize(n), pts.sigma.resize(n), pts.pair.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const char* r = bytes.data() + i * kRecord;
      std::memcpy(pts.xyz[i].data(), r, 12);
      std::memcpy(pts.rgb[i].data(), r + 12, 3);
      std::memcpy(&pts.sigma[i], r + 15, 4);
      std::memcpy(&pts.pair[i], r + 19, 4);
    }
  }
  std::vector<int> all(pts.xyz.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const std::vector<int> which = ThinToVoxels(pts.xyz, all, s_.voxel_m);
  // The tile's core (the outer tiles reach out to every point).
  const double side = grid_.tile_m * (1 << grid_.build_level), inf = 1e30;
  const Eigen::Vector2f core_lo(bi == 0 ? -inf : grid_.origin.x() + bi * side,
                                bj == by_ - 1 ? -inf : grid_.origin.y() - (bj + 1) * side);
  const Eigen::Vector2f core_hi(bi == bx_ - 1 ? inf : grid_.origin.x() + (bi + 1) * side,
                                bj == 0 ? inf : grid_.origin.y() - bj * side);
  auto in_core = [&](const Eigen::Vector3f& q) {
    return q.x() >= core_lo.x() && q.y() >= core_lo.y() && q.x() < core_hi.x() && q.y() < core_hi.y();
  };
  bool any_in_core = false;
  for (const int i : which) any_in_core = any_in_core || in_core(pts.xyz[i]);
  if (which.size() < 16 || !any_in_core) return patch;
  st.points_used = static_cast<long>(which.size());
  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = ToPcl(pts.xyz, which);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimate(s_.threads);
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
    if (n.dot(centres_[pts.pair[which[q]]].cast<float>() - p) < 0) n = -n;
    pcl::PointNormal pn;
    pn.getVector3fMap() = p;
    pn.getNormalVector3fMap() = n;
    oriented->push_back(pn);
  }
  if (oriented->size() < 16) return patch;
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
      s_.depth > 0 ? s_.depth : std::clamp(static_cast<int>(std::ceil(std::log2(1.25 * extent / (2 * s_.voxel_m)))), 5, 12);
  poisson.setDepth(depth);
  poisson.setSamplesPerNode(12);
  // One thread: PCL's Poisson on several gives a different surface from run
  // to run (measured). One tile's Poisson at a time (the lock below); the
  // other tiles' normals, trimming and decimation run beside it.
  poisson.setThreads(1);
  poisson.setInputCloud(oriented);
  pcl::PointCloud<pcl::PointNormal> surface;
  std::vector<pcl::Vertices> polygons;
  {
    const std::lock_guard<std::mutex> lock(mutex_);  // (stdout is the process's)
    const StdoutSilenced quiet;
    poisson.reconstruct(surface, polygons);
  }
  oriented.reset();
  st.poisson_faces = static_cast<long>(polygons.size());
  // Vertices within trim_m of a point; their colour and sigma the nearest point's.
  std::vector<int> nearest(surface.size(), -1);
  {
    pcl::Indices k(1);
    std::vector<float> d2(1);
    for (size_t v = 0; v < surface.size(); ++v) {
      pcl::PointXYZ q;
      q.getVector3fMap() = surface[v].getVector3fMap();
      if (tree->nearestKSearch(q, 1, k, d2) == 1 && d2[0] <= s_.trim_m * s_.trim_m) nearest[v] = which[k[0]];
    }
  }
  Mesh m;
  OpenMesh::VPropHandleT<int> point;  // the nearest point
  m.add_property(point);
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
      ++st.trimmed_faces;
      continue;
    }
    if (!in_core(centroid)) continue;  // (the neighbouring tile's)
    ++st.surface_faces;
    std::array<Mesh::VertexHandle, 3> c;
    for (int j = 0; j < 3; ++j) {
      const auto v = poly.vertices[j];
      if (!handle[v].is_valid()) {
        const Eigen::Vector3f p = surface[v].getVector3fMap();
        handle[v] = m.add_vertex(Mesh::Point(p.x(), p.y(), p.z()));
        m.property(point, handle[v]) = nearest[v];
      }
      c[j] = handle[v];
    }
    m.add_face(c[0], c[1], c[2]);  // (a face that would make the mesh non-manifold is left out)
  }
  m.request_vertex_status();
  for (const Mesh::VertexHandle v : m.vertices()) {
    if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
  }
  Decimate(&m, s_.tolerance_m, s_.max_normal_change_deg, /*height_field=*/false);
  m.garbage_collection();
  const long base = (static_cast<long>(bj) * bx_ + bi) << 32;  // (ids unique across tiles)
  std::vector<int> to(m.n_vertices(), -1);
  for (const Mesh::VertexHandle v : m.vertices()) {
    if (m.is_isolated(v)) continue;
    to[v.idx()] = static_cast<int>(patch.xyz.size());
    const Mesh::Point& p = m.point(v);
    const int near = m.property(point, v);
    patch.xyz.emplace_back(p[0], p[1], p[2]);
    patch.id.push_back(base + to[v.idx()]);
    patch.shared_by.push_back(1);
    patch.rgb.push_back(pts.rgb[near]);
    patch.sigma.push_back(pts.sigma[near]);
  }
  for (const Mesh::FaceHandle f : m.faces()) {
    std::array<int, 3> c{};
    int j = 0;
    for (const Mesh::VertexHandle v : m.fv_range(f)) c[j++] = to[v.idx()];
    patch.faces.push_back(c);
  }
  patch.full_faces = st.surface_faces;
  st.faces = static_cast<long>(patch.faces.size());
  st.tiles = 1;
  const std::lock_guard<std::mutex> lock(mutex_);
  stats_.points_used += st.points_used;
  stats_.poisson_faces += st.poisson_faces;
  stats_.trimmed_faces += st.trimmed_faces;
  stats_.surface_faces += st.surface_faces;
  stats_.faces += st.faces;
  stats_.tiles += st.tiles;
  return patch;
}

}  // namespace seamap::mesh
