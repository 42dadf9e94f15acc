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

namespace {

// Build tile `file`'s points (removed once read with `remove`). Throws
// FormatError for a file that is not whole records.
Points ReadBucket(const fs::path& file, bool remove) {
  Points pts;
  const std::string bytes = ReadTextFile(file);
  if (remove) fs::remove(file);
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
  return pts;
}

// A build tile's core, without its margin (x, y in the points' frame).
struct TileCore {
  Eigen::Vector2f lo, hi;
  bool Contains(const Eigen::Vector3f& q) const {
    return q.x() >= lo.x() && q.y() >= lo.y() && q.x() < hi.x() && q.y() < hi.y();
  }
};

// Build tile (bi, bj)'s core, of `bx` by `by` build tiles (the outer tiles
// reach out to every point).
TileCore CoreOf(const TileGrid& grid, int bx, int by, int bi, int bj) {
  const double side = grid.tile_m * (1 << grid.build_level), inf = 1e30;
  TileCore core;
  core.lo = Eigen::Vector2f(bi == 0 ? -inf : grid.origin.x() + bi * side,
                            bj == by - 1 ? -inf : grid.origin.y() - (bj + 1) * side);
  core.hi = Eigen::Vector2f(bi == bx - 1 ? inf : grid.origin.x() + (bi + 1) * side,
                            bj == 0 ? inf : grid.origin.y() - bj * side);
  return core;
}

// The normals of `cloud` (the points `which` of `pts`; `tree` over it) from
// their 16 nearest, each turned to face its pair's camera centre
// (`centres`); points without a normal are left out.
pcl::PointCloud<pcl::PointNormal>::Ptr OrientedPoints(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                      const pcl::search::KdTree<pcl::PointXYZ>::Ptr& tree,
                                                      int threads, const Points& pts, const std::vector<int>& which,
                                                      const std::vector<Eigen::Vector3d>& centres) {
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimate(threads);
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
    if (n.dot(centres[pts.pair[which[q]]].cast<float>() - p) < 0) n = -n;
    pcl::PointNormal pn;
    pn.getVector3fMap() = p;
    pn.getNormalVector3fMap() = n;
    oriented->push_back(pn);
  }
  return oriented;
}

// PCL's Poisson surface of the `oriented` points: `surface`'s vertices and
// their `polygons`. `mutex` is held while it runs, with stdout silenced.
void ReconstructPoisson(const pcl::PointCloud<pcl::PointNormal>::Ptr& oriented, const PointSurfaceSettings& s,
                        std::mutex* mutex, pcl::PointCloud<pcl::PointNormal>* surface,
                        std::vector<pcl::Vertices>* polygons) {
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
  // One thread: PCL's Poisson on several gives a different surface from run
  // to run (measured). One tile's Poisson at a time (the lock below); the
  // other tiles' normals, trimming and decimation run beside it.
  poisson.setThreads(1);
  poisson.setInputCloud(oriented);
  const std::lock_guard<std::mutex> lock(*mutex);  // (stdout is the process's)
  const StdoutSilenced quiet;
  poisson.reconstruct(*surface, *polygons);
}

// For each vertex of `surface`, the index of its nearest point among the
// tile's points `which` (`tree` over them) when that is within `trim_m`,
// else -1.
std::vector<int> NearestPoints(const pcl::PointCloud<pcl::PointNormal>& surface,
                               const pcl::search::KdTree<pcl::PointXYZ>& tree, const std::vector<int>& which,
                               double trim_m) {
  std::vector<int> nearest(surface.size(), -1);
  pcl::Indices k(1);
  std::vector<float> d2(1);
  for (size_t v = 0; v < surface.size(); ++v) {
    pcl::PointXYZ q;
    q.getVector3fMap() = surface[v].getVector3fMap();
    if (tree.nearestKSearch(q, 1, k, d2) == 1 && d2[0] <= trim_m * trim_m) nearest[v] = which[k[0]];
  }
  return nearest;
}

// Adds to `m` the Poisson triangles whose corners all have a `nearest`
// point (the others counted in st->trimmed_faces) and whose centroid is in
// `core` (counted in st->surface_faces), each new vertex's `point` its
// nearest point.
void AddTrimmedFaces(const pcl::PointCloud<pcl::PointNormal>& surface, const std::vector<pcl::Vertices>& polygons,
                     const std::vector<int>& nearest, const TileCore& core, OpenMesh::VPropHandleT<int> point, Mesh* m,
                     PointSurfaceStats* st) {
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
      ++st->trimmed_faces;
      continue;
    }
    if (!core.Contains(centroid)) continue;  // (the neighbouring tile's)
    ++st->surface_faces;
    std::array<Mesh::VertexHandle, 3> c;
    for (int j = 0; j < 3; ++j) {
      const auto v = poly.vertices[j];
      if (!handle[v].is_valid()) {
        const Eigen::Vector3f p = surface[v].getVector3fMap();
        handle[v] = m->add_vertex(Mesh::Point(p.x(), p.y(), p.z()));
        m->property(point, handle[v]) = nearest[v];
      }
      c[j] = handle[v];
    }
    m->add_face(c[0], c[1], c[2]);  // (a face that would make the mesh non-manifold is left out)
  }
}

// `m`'s vertices (but isolated ones; ids from `base`, colour and sigma their
// `point`'s in `pts`) and faces, appended to `patch`.
void AppendMesh(const Mesh& m, OpenMesh::VPropHandleT<int> point, const Points& pts, long base, SurfacePatch* patch) {
  std::vector<int> to(m.n_vertices(), -1);
  for (const Mesh::VertexHandle v : m.vertices()) {
    if (m.is_isolated(v)) continue;
    to[v.idx()] = static_cast<int>(patch->xyz.size());
    const Mesh::Point& p = m.point(v);
    const int near = m.property(point, v);
    patch->xyz.emplace_back(p[0], p[1], p[2]);
    patch->id.push_back(base + to[v.idx()]);
    patch->shared_by.push_back(1);
    patch->rgb.push_back(pts.rgb[near]);
    patch->sigma.push_back(pts.sigma[near]);
  }
  for (const Mesh::FaceHandle f : m.faces()) {
    std::array<int, 3> c{};
    int j = 0;
    for (const Mesh::VertexHandle v : m.fv_range(f)) c[j++] = to[v.idx()];
    patch->faces.push_back(c);
  }
}

}  // namespace

SurfacePatch PointSurface::Patch(int bi, int bj) {
  SurfacePatch patch;
  PointSurfaceStats st;
  // The tile's points (within its margin), thinned again (the clouds overlap).
  const fs::path file = Bucket(bi, bj);
  if (!fs::exists(file)) return patch;
  const Points pts = ReadBucket(file, remove_buckets_);
  std::vector<int> all(pts.xyz.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const std::vector<int> which = ThinToVoxels(pts.xyz, all, s_.voxel_m);
  const TileCore core = CoreOf(grid_, bx_, by_, bi, bj);
  bool any_in_core = false;
  for (const int i : which) any_in_core = any_in_core || core.Contains(pts.xyz[i]);
  if (which.size() < 16 || !any_in_core) return patch;
  st.points_used = static_cast<long>(which.size());
  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = ToPcl(pts.xyz, which);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  pcl::PointCloud<pcl::PointNormal>::Ptr oriented = OrientedPoints(cloud, tree, s_.threads, pts, which, centres_);
  if (oriented->size() < 16) return patch;
  pcl::PointCloud<pcl::PointNormal> surface;
  std::vector<pcl::Vertices> polygons;
  ReconstructPoisson(oriented, s_, &mutex_, &surface, &polygons);
  oriented.reset();
  st.poisson_faces = static_cast<long>(polygons.size());
  // Vertices within trim_m of a point; their colour and sigma the nearest point's.
  const std::vector<int> nearest = NearestPoints(surface, *tree, which, s_.trim_m);
  Mesh m;
  OpenMesh::VPropHandleT<int> point;  // the nearest point
  m.add_property(point);
  AddTrimmedFaces(surface, polygons, nearest, core, point, &m, &st);
  m.request_vertex_status();
  for (const Mesh::VertexHandle v : m.vertices()) {
    if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
  }
  Decimate(&m, s_.tolerance_m, s_.max_normal_change_deg, /*height_field=*/false);
  m.garbage_collection();
  const long base = (static_cast<long>(bj) * bx_ + bi) << 32;  // (ids unique across tiles)
  AppendMesh(m, point, pts, base, &patch);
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
