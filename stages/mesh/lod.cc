#include "lod.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "decimate.h"
#include "seamap/core/error.h"
#include "seamap/core/progress.h"

namespace seamap::mesh {

void WriteTexturedObj(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                      const TextureResult& texture, const fs::path& obj, const fs::path& png) {
  Mesh m;
  m.request_halfedge_texcoords2D();
  m.request_face_colors();
  m.request_vertex_normals();
  m.request_face_normals();
  std::vector<Mesh::VertexHandle> handle;
  handle.reserve(vertices.size());
  auto point = [&](int v) {
    return Mesh::Point(static_cast<float>(vertices[v].x()), static_cast<float>(vertices[v].y()),
                       static_cast<float>(vertices[v].z()));
  };
  for (size_t v = 0; v < vertices.size(); ++v) handle.push_back(m.add_vertex(point(static_cast<int>(v))));
  std::vector<std::pair<Mesh::FaceHandle, std::array<Mesh::VertexHandle, 3>>> added;
  added.reserve(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    std::array<Mesh::VertexHandle, 3> c = {handle[faces[f][0]], handle[faces[f][1]], handle[faces[f][2]]};
    Mesh::FaceHandle fh = m.add_face(c[0], c[1], c[2]);
    if (!fh.is_valid()) {
      // (Two fans meeting at one vertex, which OpenMesh cannot link: the
      // face gets vertices of its own.)
      for (int j = 0; j < 3; ++j) c[j] = m.add_vertex(point(faces[f][j]));
      fh = m.add_face(c[0], c[1], c[2]);
      if (!fh.is_valid()) throw Error("mesh: a degenerate face cannot be written to " + obj.string());
    }
    m.set_color(fh, Mesh::Color(255, 255, 255));  // one material: the atlas
    added.push_back({fh, c});
  }
  // Every halfedge's (the writer lists the boundary's too), then the faces'.
  for (const Mesh::HalfedgeHandle h : m.halfedges()) m.set_texcoord2D(h, Mesh::TexCoord2D(0, 0));
  for (size_t f = 0; f < faces.size(); ++f) {
    const auto& [fh, c] = added[f];
    for (const Mesh::HalfedgeHandle h : m.fh_range(fh)) {
      const Mesh::VertexHandle to = m.to_vertex_handle(h);
      for (int j = 0; j < 3; ++j) {
        if (c[j] == to) m.set_texcoord2D(h, Mesh::TexCoord2D(texture.uv[f][j].x(), texture.uv[f][j].y()));
      }
    }
  }
  m.update_normals();
  const fs::path scratch = obj.parent_path() / ("." + obj.stem().string() + ".tmp");
  fs::remove_all(scratch);
  fs::create_directories(scratch);
  const fs::path mtl = fs::path(obj).replace_extension(".mtl");
  const OpenMesh::IO::Options options =
      OpenMesh::IO::Options::FaceTexCoord | OpenMesh::IO::Options::FaceColor | OpenMesh::IO::Options::VertexNormal;
  omlog().disable();  // (OpenMesh's writer logs every file on stdout)
  if (!OpenMesh::IO::write_mesh(m, (scratch / obj.filename()).string(), options, 9)) {
    throw IoError(obj.string(), "OBJ write failed");
  }
  // OpenMesh 9.0 names the material (mat0) but cannot give it a texture map,
  // and calls its material file <stem>.mat: the material file is ours, and
  // the OBJ's mtllib line names it.
  {
    std::string text = ReadTextFile(scratch / obj.filename());
    const std::string theirs = "mtllib " + obj.stem().string() + ".mat\n";
    const size_t at = text.find(theirs);
    if (at == std::string::npos || at > 200) throw Error("mesh: OpenMesh's OBJ has no mtllib line: " + obj.string());
    text.replace(at, theirs.size(), "mtllib " + mtl.filename().string() + "\n");
    AtomicFile file(scratch / obj.filename());
    file.stream() << text;
    file.Commit();
  }
  {
    AtomicFile file(scratch / mtl.filename());
    file.stream() << "# seamap mesh texture\nnewmtl mat0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd "
                  << png.filename().string() << "\n";
    file.Commit();
  }
  if (!cv::imwrite((scratch / png.filename()).string(), texture.atlas)) throw IoError(png.string(), "PNG write failed");
  fs::rename(scratch / png.filename(), png);
  fs::rename(scratch / mtl.filename(), mtl);
  fs::rename(scratch / obj.filename(), obj);
  fs::remove_all(scratch);
}

nlohmann::json WriteLevelsOfDetail(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3d>& ned,
                                   const std::vector<std::array<int, 3>>& faces, const PinholeCamera& camera,
                                   const std::vector<CameraView>& views, const LodSettings& s,
                                   const nlohmann::json& georef, const fs::path& dir) {
  const fs::path scratch = dir.parent_path() / ("." + dir.filename().string() + ".tmp");
  fs::remove_all(scratch);
  fs::create_directories(scratch);
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Eigen::Vector3d& v : vertices) {
    x0 = std::min(x0, v.x()), y0 = std::min(y0, v.y()), x1 = std::max(x1, v.x()), y1 = std::max(y1, v.y());
  }
  const double t = s.tile_m;
  const int nx = std::max(1, static_cast<int>(std::ceil((x1 - x0) / t))), ny = std::max(1, static_cast<int>(std::ceil((y1 - y0) / t)));
  int levels = 1;
  while (std::max(nx, ny) > (1 << (levels - 1))) ++levels;
  // The finest tile of each face: column i from the west, row j from the south.
  std::vector<std::pair<int, int>> tile_of(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    const Eigen::Vector3d c = (vertices[faces[f][0]] + vertices[faces[f][1]] + vertices[faces[f][2]]) / 3;
    tile_of[f] = {std::clamp(static_cast<int>((c.x() - x0) / t), 0, nx - 1),
                  std::clamp(static_cast<int>((c.y() - y0) / t), 0, ny - 1)};
  }
  const Eigen::Vector3d offset(georef["offset_m"][0].get<double>(), georef["offset_m"][1].get<double>(),
                               georef["offset_m"][2].get<double>());
  nlohmann::json level_list = nlohmann::json::array();
  std::set<std::pair<int, int>> finer;  // the next finer level's tiles
  int64_t total_tiles = 0;
  for (int k = 0; k < levels; ++k) {
    std::set<std::pair<int, int>> keys;
    for (const auto& ij : tile_of) keys.insert({ij.first >> k, ij.second >> k});
    total_tiles += static_cast<int64_t>(keys.size());
  }
  Progress progress("mesh levels of detail", total_tiles);
  for (int k = 0; k < levels; ++k) {  // k: levels above the finest
    const int level = levels - 1 - k;
    std::map<std::pair<int, int>, std::vector<int>> groups;
    for (size_t f = 0; f < faces.size(); ++f) groups[{tile_of[f].first >> k, tile_of[f].second >> k}].push_back(static_cast<int>(f));
    const double tolerance = s.finest_error_m * ((1 << k) - 1);
    TextureSettings ts = s.texture;
    ts.texel_scale = s.texture.texel_scale / (1 << k);
    ts.atlas_max_px = std::min(s.texture.atlas_max_px, 4096);
    ts.show_progress = false;
    nlohmann::json tiles = nlohmann::json::array();
    long level_faces = 0;
    fs::create_directories(scratch / fmt::format("L{}", level));
    for (const auto& [key, members] : groups) {
      progress.Tick();
      // The tile's part of the finest mesh; a face OpenMesh refuses (two
      // faces meeting at a vertex only, at a tile corner) stays as it is.
      Mesh m;
      OpenMesh::VPropHandleT<int> original;
      m.add_property(original);
      std::map<int, Mesh::VertexHandle> handle;
      auto add = [&](int v) {
        const auto it = handle.find(v);
        if (it != handle.end()) return it->second;
        const Mesh::VertexHandle h =
            m.add_vertex(Mesh::Point(static_cast<float>(vertices[v].x()), static_cast<float>(vertices[v].y()),
                                     static_cast<float>(vertices[v].z())));
        m.property(original, h) = v;
        return handle[v] = h;
      };
      std::vector<std::array<int, 3>> kept;
      for (const int f : members) {
        if (!m.add_face(add(faces[f][0]), add(faces[f][1]), add(faces[f][2])).is_valid()) kept.push_back(faces[f]);
      }
      if (k > 0) {
        m.request_vertex_status();
        for (const Mesh::VertexHandle v : m.vertices()) {
          if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
        }
        Decimate(&m, tolerance, s.max_normal_change_deg);
        m.garbage_collection();
      }
      std::vector<Eigen::Vector3d> tv, tn;
      std::vector<std::array<int, 3>> tf;
      std::map<int, int> index;  // original vertex -> tile vertex
      auto tile_vertex = [&](int v) {
        const auto it = index.find(v);
        if (it != index.end()) return it->second;
        tv.push_back(vertices[v]);
        tn.push_back(ned[v]);
        return index[v] = static_cast<int>(tv.size()) - 1;
      };
      for (const Mesh::FaceHandle f : m.faces()) {
        std::array<int, 3> c{};
        int j = 0;
        for (const Mesh::VertexHandle v : m.fv_range(f)) c[j++] = tile_vertex(m.property(original, v));
        tf.push_back(c);
      }
      for (const std::array<int, 3>& f : kept) tf.push_back({tile_vertex(f[0]), tile_vertex(f[1]), tile_vertex(f[2])});
      const TextureResult texture = TextureFaces(tn, tf, camera, views, ts);
      const std::string name = fmt::format("L{}/{}_{}", level, key.first, key.second);
      WriteTexturedObj(tv, tf, texture, scratch / (name + ".obj"), scratch / (name + ".png"));
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
      for (const Eigen::Vector3d& v : tv) lo = lo.cwiseMin(v + offset), hi = hi.cwiseMax(v + offset);
      nlohmann::json children = nlohmann::json::array();
      for (int a = 0; a < 2 && k > 0; ++a) {
        for (int b = 0; b < 2; ++b) {
          const std::pair<int, int> child(2 * key.first + a, 2 * key.second + b);
          if (finer.count(child)) children.push_back(fmt::format("L{}/{}_{}.obj", level + 1, child.first, child.second));
        }
      }
      tiles.push_back({{"file", name + ".obj"},
                       {"i", key.first},
                       {"j", key.second},
                       {"bounds_m", {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()}},
                       {"faces", tf.size()},
                       {"textured_faces", texture.textured_faces},
                       {"atlas_px", {texture.atlas.cols, texture.atlas.rows}},
                       {"children", children}});
      level_faces += static_cast<long>(tf.size());
    }
    finer.clear();
    for (const auto& g : groups) finer.insert(g.first);
    level_list.push_back({{"level", level},
                          {"tile_m", t * (1 << k)},
                          {"geometric_error_m", s.finest_error_m * (1 << k)},
                          {"texel_scale", ts.texel_scale},
                          {"faces", level_faces},
                          {"tiles", tiles}});
    spdlog::info("mesh: level {} of detail: {} tiles of {:.2f} m, {} faces, geometric error {:.4f} m", level,
                 tiles.size(), t * (1 << k), level_faces, s.finest_error_m * (1 << k));
  }
  progress.Finish();
  std::reverse(level_list.begin(), level_list.end());
  nlohmann::json index = {
      {"format", "seamap tiles 1"},
      {"crs", georef["crs"]},
      {"crs_wkt", georef["crs_wkt"]},
      {"offset_m", georef["offset_m"]},
      {"axes", georef["axes"]},
      {"tiles", "L<level>/<i>_<j>.obj (+ .mtl, .png): column i from the west, row j from the south; level 0 is "
                "the coarsest, each level halves the tile edge and the geometric error; a tile's children are "
                "the next level's tiles inside it"},
      {"paging", "start at level 0; replace a tile by its children while its geometric error, seen from the "
                 "viewer, exceeds the screen's tolerance"},
      {"origin_m", {x0 + offset.x(), y0 + offset.y()}},
      {"levels", level_list}};
  {
    AtomicFile file(scratch / "index.json");
    file.stream() << index.dump(1) << "\n";
    file.Commit();
  }
  fs::remove_all(dir);
  fs::rename(scratch, dir);
  return index;
}

}  // namespace seamap::mesh
