#include "lod.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "decimate.h"
#include "seamap/core/error.h"
#include "seamap/core/progress.h"

namespace seamap::mesh {
namespace {

std::string Material(const std::string& name, const std::string& map) {
  return fmt::format("newmtl {}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {}\n", name, map);
}

}  // namespace

void WriteTexturedObj(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                      const std::vector<std::array<Eigen::Vector2f, 3>>& uv, const std::string& map,
                      const fs::path& obj) {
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
        if (c[j] == to) m.set_texcoord2D(h, Mesh::TexCoord2D(uv[f][j].x(), uv[f][j].y()));
      }
    }
  }
  m.update_normals();
  // (A folder of its own for OpenMesh's two files, removed on the way out;
  // never committed.)
  const StagingDir scratch_dir(obj.parent_path() / ("." + obj.stem().string() + ".scratch"));
  const fs::path& scratch = scratch_dir.path();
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
  std::string text = ReadTextFile(scratch / obj.filename());
  const std::string theirs = "mtllib " + obj.stem().string() + ".mat\n";
  const size_t at = text.find(theirs);
  if (at == std::string::npos || at > 200) throw Error("mesh: OpenMesh's OBJ has no mtllib line: " + obj.string());
  text.replace(at, theirs.size(), "mtllib " + mtl.filename().string() + "\n");
  WriteFileAtomic(mtl, "# seamap mesh texture\n" + Material("mat0", map));
  WriteFileAtomic(obj, text);
}

void JoinTileObjs(const std::vector<fs::path>& tiles, const std::vector<std::string>& maps, const fs::path& obj) {
  const fs::path mtl = fs::path(obj).replace_extension(".mtl");
  AtomicFile out(obj);
  std::ostream& o = out.stream();
  o << "# seamap mesh: " << tiles.size() << " tiles, each its own material\nmtllib " << mtl.filename().string() << "\n";
  std::string materials = "# seamap mesh texture: the finest tiles' atlases\n";
  long offset[3] = {0, 0, 0}, count[3] = {0, 0, 0};  // v, vt, vn
  for (size_t k = 0; k < tiles.size(); ++k) {
    std::ifstream in(tiles[k]);
    if (!in) throw IoError(tiles[k].string(), "cannot read the tile's OBJ");
    const std::string name = fmt::format("tile{}", k);
    materials += Material(name, maps[k]);
    std::string line;
    long lineno = 0;
    while (std::getline(in, line)) {
      ++lineno;
      if (line.rfind("v ", 0) == 0) {
        ++count[0];
      } else if (line.rfind("vt ", 0) == 0) {
        ++count[1];
      } else if (line.rfind("vn ", 0) == 0) {
        ++count[2];
      } else if (line.rfind("usemtl ", 0) == 0) {
        line = "usemtl " + name;
      } else if (line.rfind("f ", 0) == 0) {
        // Each corner v/vt/vn, indices from 1 within the tile: shifted by
        // the earlier tiles' counts.
        std::istringstream corners(line.substr(2));
        std::string corner, shifted = "f";
        while (corners >> corner) {
          shifted += ' ';
          size_t start = 0;
          for (int part = 0; part < 3 && start <= corner.size(); ++part) {
            const size_t end = std::min(corner.find('/', start), corner.size());
            if (end > start) {
              const long index = std::stol(corner.substr(start, end - start));
              if (index < 1) throw FormatError(tiles[k].string(), fmt::format("line {}: expected 1-based indices", lineno));
              shifted += std::to_string(index + offset[part]);
            }
            if (end < corner.size()) shifted += '/';
            start = end + 1;
          }
        }
        line = shifted;
      } else {
        continue;  // (comments, mtllib)
      }
      o << line << '\n';
    }
    for (int i = 0; i < 3; ++i) offset[i] = count[i];
  }
  WriteFileAtomic(mtl, materials);
  out.Commit();
}

LodResult WriteLevelsOfDetail(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3d>& ned,
                              const std::vector<std::array<int, 3>>& faces, const PinholeCamera& camera,
                              const std::vector<CameraView>& views, const LodSettings& s, const nlohmann::json& georef,
                              const fs::path& dir, PreviewRenderer* preview) {
  LodResult result;
  result.texel_scale = s.texture.texel_scale;
  double seam_raw = 0, seam_levelled = 0;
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
  std::map<std::pair<int, int>, std::vector<std::array<int, 3>>> finer_faces;  // and their faces
  int64_t total_tiles = 0;
  for (int k = 0; k < levels; ++k) {
    std::set<std::pair<int, int>> keys;
    for (const auto& ij : tile_of) keys.insert({ij.first >> k, ij.second >> k});
    total_tiles += static_cast<int64_t>(keys.size());
  }
  Progress progress("mesh levels of detail", total_tiles);
  for (int k = 0; k < levels; ++k) {  // k: levels above the finest
    const int level = levels - 1 - k;
    // Each tile's faces (vertices of the finest mesh): the finest level
    // cuts the mesh, each coarser tile joins its children's (decimated) faces.
    std::map<std::pair<int, int>, std::vector<std::array<int, 3>>> groups;
    if (k == 0) {
      for (size_t f = 0; f < faces.size(); ++f) groups[tile_of[f]].push_back(faces[f]);
    } else {
      for (auto& [child, child_faces] : finer_faces) {
        std::vector<std::array<int, 3>>& g = groups[{child.first >> 1, child.second >> 1}];
        g.insert(g.end(), child_faces.begin(), child_faces.end());
        std::vector<std::array<int, 3>>().swap(child_faces);
      }
    }
    finer_faces.clear();
    // The finer level is within (2^(k-1) - 1) finest bounds of the finest
    // mesh; a step of 2^(k-1) more keeps this level within 2^k - 1.
    const double tolerance = k == 0 ? 0 : s.finest_error_m * (1 << (k - 1));
    TextureSettings ts = s.texture;
    ts.texel_scale = s.texture.texel_scale / (1 << k);
    ts.show_progress = false;
    nlohmann::json tiles = nlohmann::json::array();
    long level_faces = 0;
    fs::create_directories(dir / fmt::format("L{}", level));
    for (const auto& [key, group] : groups) {
      progress.Tick();
      // The tile's faces; a face OpenMesh refuses (two faces meeting at a
      // vertex only, at a tile corner) stays as it is.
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
      std::vector<int> kept;  // indices into group
      for (size_t q = 0; q < group.size(); ++q) {
        const std::array<int, 3>& f = group[q];
        if (!m.add_face(add(f[0]), add(f[1]), add(f[2])).is_valid()) kept.push_back(static_cast<int>(q));
      }
      if (k > 0) {
        m.request_vertex_status();
        for (const Mesh::VertexHandle v : m.vertices()) {
          if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
        }
        for (const int q : kept) {  // (the refused faces' corners stay, so that those faces stay in place)
          for (const int v : group[q]) m.status(handle.at(v)).set_locked(true);
        }
        Decimate(&m, tolerance, s.max_normal_change_deg, s.height_field);
        m.garbage_collection();
      }
      std::vector<Eigen::Vector3d> tv, tn;
      std::vector<std::array<int, 3>> tf;
      std::vector<std::array<int, 3>>& global = finer_faces[key];  // for the next coarser level
      std::map<int, int> index;  // original vertex -> tile vertex
      auto tile_vertex = [&](int v) {
        const auto it = index.find(v);
        if (it != index.end()) return it->second;
        tv.push_back(vertices[v]);
        tn.push_back(ned[v]);
        return index[v] = static_cast<int>(tv.size()) - 1;
      };
      for (const Mesh::FaceHandle f : m.faces()) {
        std::array<int, 3> c{}, g{};
        int j = 0;
        for (const Mesh::VertexHandle v : m.fv_range(f)) {
          g[j] = m.property(original, v);
          c[j] = tile_vertex(g[j]);
          ++j;
        }
        tf.push_back(c);
        global.push_back(g);
      }
      for (const int q : kept) {
        const std::array<int, 3>& f = group[q];
        tf.push_back({tile_vertex(f[0]), tile_vertex(f[1]), tile_vertex(f[2])});
        global.push_back(f);
      }
      m = Mesh();
      const TextureResult texture = TextureFaces(tn, tf, camera, views, ts);
      const std::string name = fmt::format("L{}/{}_{}", level, key.first, key.second);
      if (!cv::imwrite((dir / (name + ".png")).string(), texture.atlas)) {
        throw IoError((dir / (name + ".png")).string(), "PNG write failed");
      }
      WriteTexturedObj(tv, tf, texture.uv, fs::path(name).filename().string() + ".png", dir / (name + ".obj"));
      if (k == 0) {
        // The finest tiles' textures are the mesh's.
        result.atlases.push_back(name + ".png");
        result.textured_faces += texture.textured_faces;
        result.charts += texture.charts;
        result.largest_atlas_width = std::max(result.largest_atlas_width, texture.atlas.cols);
        result.largest_atlas_height = std::max(result.largest_atlas_height, texture.atlas.rows);
        result.texel_scale = std::min(result.texel_scale, texture.texel_scale);
        seam_raw += texture.seam_step_raw * static_cast<double>(tf.size());
        seam_levelled += texture.seam_step_levelled * static_cast<double>(tf.size());
        if (preview) preview->Draw(tv, tf, texture);
      }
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
  WriteFileAtomic(dir / "index.json", index.dump(1) + "\n");
  result.seam_step_raw = seam_raw / std::max<size_t>(1, faces.size());
  result.seam_step_levelled = seam_levelled / std::max<size_t>(1, faces.size());
  result.index = std::move(index);
  return result;
}

}  // namespace seamap::mesh
