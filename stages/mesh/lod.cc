#include "lod.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <unordered_map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "decimate.h"
#include "seamap/core/error.h"
#include "seamap/core/image.h"
#include "seamap/core/parallel.h"
#include "seamap/core/progress.h"

namespace seamap::mesh {
namespace {

std::string Material(const std::string& name, const std::string& map) {
  return fmt::format("newmtl {}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {}\n", name, map);
}

// A tile OBJ's face line ("f" and corners v/vt/vn, indices from 1 within
// the tile) with each index shifted by the earlier tiles' counts `offset`
// (v, vt, vn). Throws FormatError naming `tile` and `lineno` for an index
// below 1.
std::string ShiftedFace(const std::string& line, const long offset[3], const fs::path& tile, long lineno) {
  std::istringstream corners(line.substr(2));
  std::string corner, shifted = "f";
  while (corners >> corner) {
    shifted += ' ';
    size_t start = 0;
    for (int part = 0; part < 3 && start <= corner.size(); ++part) {
      const size_t end = std::min(corner.find('/', start), corner.size());
      if (end > start) {
        const long index = std::stol(corner.substr(start, end - start));
        if (index < 1) throw FormatError(tile.string(), fmt::format("line {}: expected 1-based indices", lineno));
        shifted += std::to_string(index + offset[part]);
      }
      if (end < corner.size()) shifted += '/';
      start = end + 1;
    }
  }
  return shifted;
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
        line = ShiftedFace(line, offset, tiles[k], lineno);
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

namespace {

// A tile's faces as its parent takes them: its vertices (with their ids,
// equal for one vertex in several tiles) and faces.
struct Piece {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<long> id;
  std::vector<std::array<int, 3>> faces;
  std::vector<uint8_t> holders;  // (finest tiles) how many finest tiles hold each vertex
};

// A build tile's surface with each face's finest tile, and how many finest
// tiles hold each vertex (in this build tile, times the build tiles that
// hold it: the tiles' lattice is the same in each).
struct Cut {
  SurfacePatch patch;
  std::vector<std::pair<int, int>> fine;
  std::vector<uint8_t> holders;
};

class TileTree {
 public:
  TileTree(const TileGrid& grid, const PatchBuilder& build, const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& to_ned,
           const PinholeCamera& camera, const std::vector<CameraView>& views, const LodSettings& s,
           const Eigen::Vector3d& offset, const fs::path& dir, PreviewRenderer* preview, PlyStream* ply)
      : grid_(grid), build_(build), to_ned_(to_ned), camera_(camera), views_(views), s_(s), offset_(offset), dir_(dir),
        preview_(preview), ply_(ply), top_(grid.TopLevel()) {
    if (grid.build_level > top_) throw Error("mesh: the build tiles are larger than the survey's tile tree");
    levels_.resize(static_cast<size_t>(top_) + 1);
    written_.resize(levels_.size());
    const int b = 1 << grid.build_level;
    progress_ = std::make_unique<Progress>(
        "mesh tiles", static_cast<int64_t>((grid.nx + b - 1) / b) * ((grid.ny + b - 1) / b));
  }

  LodResult Run(const nlohmann::json& georef) {
    result_.texel_scale = s_.texture.texel_scale;
    Walk(top_, 0, 0, nullptr);
    progress_->Finish();
    if (ply_->faces() == 0) return std::move(result_);  // (nothing to index: the caller refuses the input)
    nlohmann::json level_list = nlohmann::json::array();
    for (int level = 0; level <= top_; ++level) {
      const int k = top_ - level;
      level_list.push_back({{"level", level},
                            {"tile_m", grid_.tile_m * (1 << k)},
                            {"geometric_error_m", s_.finest_error_m * (1 << k)},
                            {"texel_scale", s_.texture.texel_scale / (1 << k)},
                            {"faces", levels_[level].faces},
                            {"tiles", levels_[level].tiles}});
      spdlog::info("mesh: level {} of detail: {} tiles of {:.2f} m, {} faces, geometric error {:.4f} m", level,
                   levels_[level].tiles.size(), grid_.tile_m * (1 << k), levels_[level].faces,
                   s_.finest_error_m * (1 << k));
    }
    nlohmann::json index = {
        {"format", "seamap tiles 2"},
        {"crs", georef["crs"]},
        {"crs_wkt", georef["crs_wkt"]},
        {"offset_m", georef["offset_m"]},
        {"axes", georef["axes"]},
        {"tiles", "L<level>/<i>_<j>.obj (+ .mtl, .png): column i from the west, row j from the north, from origin_m "
                  "(the north-west corner); level 0 is the coarsest, each level halves the tile edge and the "
                  "geometric error; a tile's children are the next level's tiles inside it: (2i + a, 2j + b), a "
                  "and b in {0, 1}"},
        {"paging", "start at level 0; replace a tile by its children while its geometric error, seen from the "
                   "viewer, exceeds the screen's tolerance"},
        {"origin_m", {grid_.origin.x() + offset_.x(), grid_.origin.y() + offset_.y()}},
        {"levels", level_list}};
    WriteFileAtomic(dir_ / "index.json", index.dump(1) + "\n");
    const long finest_faces = levels_.back().faces;
    result_.seam_step_raw = seam_raw_ / std::max<long>(1, finest_faces);
    result_.seam_step_levelled = seam_levelled_ / std::max<long>(1, finest_faces);
    auto quantile = [&](const std::array<long, 2560>& h, double q) {
      long seen = 0;
      for (int b = 0; b < 2560; ++b)
        if ((seen += h[b]) >= q * result_.tile_seam_vertices) return (b + 0.5) / 10;
      return 0.0;
    };
    if (result_.tile_seam_vertices > 0) {
      result_.tile_seam_step_raw = quantile(seam_raw_hist_, 0.5);
      result_.tile_seam_step_levelled = quantile(seam_levelled_hist_, 0.5);
      result_.tile_seam_step_raw_p90 = quantile(seam_raw_hist_, 0.9);
      result_.tile_seam_step_levelled_p90 = quantile(seam_levelled_hist_, 0.9);
    }
    result_.vertices = ply_->vertices();
    result_.faces = ply_->faces();
    result_.index = std::move(index);
    return std::move(result_);
  }

 private:
  struct Level {
    nlohmann::json tiles = nlohmann::json::array();
    long faces = 0;
  };

  bool InGrid(int k, int i, int j) const { return i * (1 << k) < grid_.nx && j * (1 << k) < grid_.ny; }

  // Build tile (bi, bj), its faces' finest tiles, and its vertices and
  // faces written to the PLY.
  Cut Build(int bi, int bj) const {
    Cut cut;
    cut.patch = build_(bi, bj);
    const SurfacePatch& p = cut.patch;
    const int b = 1 << grid_.build_level;
    cut.fine.reserve(p.faces.size());
    for (const std::array<int, 3>& f : p.faces) {
      const Eigen::Vector3d c = (p.xyz[f[0]] + p.xyz[f[1]] + p.xyz[f[2]]) / 3;
      cut.fine.emplace_back(
          std::clamp(static_cast<int>(std::floor((c.x() - grid_.origin.x()) / grid_.tile_m)), bi * b,
                     std::min(grid_.nx, (bi + 1) * b) - 1),
          std::clamp(static_cast<int>(std::floor((grid_.origin.y() - c.y()) / grid_.tile_m)), bj * b,
                     std::min(grid_.ny, (bj + 1) * b) - 1));
    }
    std::vector<std::array<std::pair<int, int>, 4>> seen(p.xyz.size());
    std::vector<uint8_t> count(p.xyz.size(), 0);
    for (size_t f = 0; f < p.faces.size(); ++f) {
      for (const int v : p.faces[f]) {
        if (std::find(seen[v].begin(), seen[v].begin() + count[v], cut.fine[f]) != seen[v].begin() + count[v]) continue;
        if (count[v] < 4) seen[v][count[v]++] = cut.fine[f];
      }
    }
    cut.holders.resize(p.xyz.size());
    for (size_t v = 0; v < p.xyz.size(); ++v) cut.holders[v] = static_cast<uint8_t>(std::min(4, count[v] * p.shared_by[v]));
    return cut;
  }

  void WritePly(const SurfacePatch& p) {
    std::vector<long> index(p.xyz.size(), -1);
    for (size_t v = 0; v < p.xyz.size(); ++v) {
      if (p.shared_by[v] > 1) {
        const auto it = shared_.find(p.id[v]);
        if (it != shared_.end()) {
          index[v] = it->second.first;
          if (++it->second.second >= p.shared_by[v]) shared_.erase(it);  // (no other tile holds it)
          continue;
        }
      }
      index[v] = ply_->AddVertex(p.xyz[v].cast<float>(), p.rgb[v], p.sigma[v]);
      if (p.shared_by[v] > 1) shared_[p.id[v]] = {index[v], 1};
    }
    for (const std::array<int, 3>& f : p.faces) ply_->AddFace({index[f[0]], index[f[1]], index[f[2]]});
    result_.full_faces += p.full_faces;
    result_.build_tiles += p.faces.empty() ? 0 : 1;
  }

  // Tile (i, j) of the level k above the finest: its piece for the parent
  // (empty when it has no faces). `cut`: the build tile holding it, when
  // k is at or below the build level.
  Piece Walk(int k, int i, int j, const Cut* cut) {
    if (!InGrid(k, i, j)) return {};
    const int m = grid_.build_level;
    std::optional<Cut> own;
    if (k == m && cut == nullptr) {  // (the root is a build tile)
      own = Build(i, j);
      progress_->Tick();
      WritePly(own->patch);
      cut = &*own;
    }
    Piece piece;
    if (k == 0) {
      std::unordered_map<int, int> local;
      const SurfacePatch& p = cut->patch;
      for (size_t f = 0; f < p.faces.size(); ++f) {
        if (cut->fine[f] != std::make_pair(i, j)) continue;
        std::array<int, 3> c{};
        for (int q = 0; q < 3; ++q) {
          const auto [it, added] = local.emplace(p.faces[f][q], static_cast<int>(piece.xyz.size()));
          if (added) {
            piece.xyz.push_back(p.xyz[p.faces[f][q]]);
            piece.id.push_back(p.id[p.faces[f][q]]);
            piece.holders.push_back(cut->holders[p.faces[f][q]]);
          }
          c[q] = it->second;
        }
        piece.faces.push_back(c);
      }
    } else {
      std::array<Piece, 4> children;
      if (k == m + 1) {
        // The (up to four) build tiles, built at once.
        std::array<std::optional<Cut>, 4> built;
        std::vector<int> present;
        for (int c = 0; c < 4; ++c)
          if (InGrid(k - 1, 2 * i + c % 2, 2 * j + c / 2)) present.push_back(c);
        ParallelFor(static_cast<int>(present.size()), s_.threads, [&](int q, int) {
          const int c = present[q];
          built[c] = Build(2 * i + c % 2, 2 * j + c / 2);
        });
        for (const int c : present) {
          progress_->Tick();
          WritePly(built[c]->patch);
        }
        for (const int c : present) {
          children[c] = Walk(k - 1, 2 * i + c % 2, 2 * j + c / 2, &*built[c]);
          built[c].reset();
        }
      } else {
        for (int c = 0; c < 4; ++c) children[c] = Walk(k - 1, 2 * i + c % 2, 2 * j + c / 2, cut);
      }
      own.reset();
      piece = Join(k, &children);
    }
    if (piece.faces.empty()) return piece;
    WriteTile(k, i, j, piece);
    return piece;
  }

  // Each vertex's colour as the tile's atlas shows it: the atlas sampled at
  // its texture coordinate in each face around it, averaged (negative where
  // no textured face holds it).
  static std::vector<cv::Vec3f> VertexColoursShown(const Piece& piece, const TextureResult& texture) {
    std::vector<cv::Vec4f> sum(piece.xyz.size(), cv::Vec4f(0, 0, 0, 0));
    const cv::Mat& atlas = texture.atlas;
    for (size_t f = 0; f < piece.faces.size(); ++f) {
      if (texture.face_view[f] < 0) continue;
      for (int q = 0; q < 3; ++q) {
        const Eigen::Vector2f& t = texture.uv[f][q];
        const cv::Vec3f c = BilinearBgr(atlas, t.x() * atlas.cols - 0.5, (1 - t.y()) * atlas.rows - 0.5);
        sum[piece.faces[f][q]] += cv::Vec4f(c[0], c[1], c[2], 1);
      }
    }
    std::vector<cv::Vec3f> shown(piece.xyz.size(), cv::Vec3f(-1, -1, -1));
    for (size_t v = 0; v < sum.size(); ++v) {
      if (sum[v][3] > 0) shown[v] = cv::Vec3f(sum[v][0], sum[v][1], sum[v][2]) / sum[v][3];
    }
    return shown;
  }

  // The piece's vertices on its boundary (an edge of one face).
  static std::vector<char> BoundaryVertices(const Piece& piece) {
    std::unordered_map<long, int> edges;
    const long n = static_cast<long>(piece.xyz.size());
    for (const std::array<int, 3>& f : piece.faces)
      for (int q = 0; q < 3; ++q) ++edges[std::min(f[q], f[(q + 1) % 3]) * n + std::max(f[q], f[(q + 1) % 3])];
    std::vector<char> boundary(piece.xyz.size(), 0);
    for (const auto& [edge, count] : edges) {
      if (count == 1) boundary[edge / n] = boundary[edge % n] = 1;
    }
    return boundary;
  }

  // The children's faces joined (a vertex in two children once) and
  // decimated, the tile's edges kept.
  Piece Join(int k, std::array<Piece, 4>* children) const {
    Mesh m;
    OpenMesh::VPropHandleT<int> original;
    m.add_property(original);
    Piece all;
    std::unordered_map<long, int> by_id;
    std::vector<std::array<int, 3>> faces;
    for (Piece& child : *children) {
      for (const std::array<int, 3>& f : child.faces) {
        std::array<int, 3> c{};
        for (int q = 0; q < 3; ++q) {
          const auto [it, added] = by_id.emplace(child.id[f[q]], static_cast<int>(all.xyz.size()));
          if (added) all.xyz.push_back(child.xyz[f[q]]), all.id.push_back(child.id[f[q]]);
          c[q] = it->second;
        }
        faces.push_back(c);
      }
      child = Piece();
    }
    if (faces.empty()) return {};
    std::vector<Mesh::VertexHandle> handle(all.xyz.size());
    auto add = [&](int v) {
      if (!handle[v].is_valid()) {
        handle[v] = m.add_vertex(Mesh::Point(static_cast<float>(all.xyz[v].x()), static_cast<float>(all.xyz[v].y()),
                                             static_cast<float>(all.xyz[v].z())));
        m.property(original, handle[v]) = v;
      }
      return handle[v];
    };
    // A face OpenMesh refuses (two faces meeting at a vertex only, at a tile
    // corner) stays as it is, with its corners.
    std::vector<int> refused;
    for (size_t q = 0; q < faces.size(); ++q) {
      const std::array<int, 3>& f = faces[q];
      if (!m.add_face(add(f[0]), add(f[1]), add(f[2])).is_valid()) refused.push_back(static_cast<int>(q));
    }
    m.request_vertex_status();
    for (const Mesh::VertexHandle v : m.vertices()) {
      if (m.is_boundary(v) || m.is_isolated(v)) m.status(v).set_locked(true);
    }
    for (const int q : refused)
      for (const int v : faces[q]) m.status(handle[v]).set_locked(true);
    // The finer level is within (2^(k-1) - 1) finest bounds of the finest
    // mesh; a step of 2^(k-1) more keeps this level within 2^k - 1.
    Decimate(&m, s_.finest_error_m * (1 << (k - 1)), s_.max_normal_change_deg, s_.height_field);
    m.garbage_collection();
    Piece piece;
    std::vector<int> local(all.xyz.size(), -1);
    auto keep = [&](int v) {
      if (local[v] < 0) {
        local[v] = static_cast<int>(piece.xyz.size());
        piece.xyz.push_back(all.xyz[v]);
        piece.id.push_back(all.id[v]);
      }
      return local[v];
    };
    for (const Mesh::FaceHandle f : m.faces()) {
      std::array<int, 3> c{};
      int q = 0;
      for (const Mesh::VertexHandle v : m.fv_range(f)) c[q++] = keep(m.property(original, v));
      piece.faces.push_back(c);
    }
    for (const int q : refused) piece.faces.push_back({keep(faces[q][0]), keep(faces[q][1]), keep(faces[q][2])});
    return piece;
  }

  // The tile's OBJ, atlas and index entry.
  void WriteTile(int k, int i, int j, const Piece& piece) {
    const int level = top_ - k;
    std::vector<Eigen::Vector3d> ned(piece.xyz.size());
    for (size_t v = 0; v < ned.size(); ++v) ned[v] = to_ned_(piece.xyz[v]);
    TextureSettings ts = s_.texture;
    ts.texel_scale = s_.texture.texel_scale / (1 << k);
    ts.show_progress = false;
    // The finest tiles are levelled to the colours their neighbours, done
    // before them, gave the vertices they share (those on the tile's
    // boundary that another finest tile holds).
    std::vector<char> boundary;
    std::vector<cv::Vec3f> anchors;
    if (k == 0) {
      boundary = BoundaryVertices(piece);
      anchors.assign(piece.xyz.size(), cv::Vec3f(-1, -1, -1));
      for (size_t v = 0; v < piece.xyz.size(); ++v) {
        boundary[v] = boundary[v] && piece.holders[v] > 1;
        if (!boundary[v]) continue;
        const auto it = edge_colours_.find(piece.id[v]);
        if (it != edge_colours_.end() && it->second.levelled[0] >= 0) anchors[v] = it->second.levelled;
      }
    }
    const TextureResult texture = TextureFaces(ned, piece.faces, camera_, views_, ts, &anchors);
    const std::vector<cv::Vec3f> shown = k == 0 ? VertexColoursShown(piece, texture) : std::vector<cv::Vec3f>();
    for (size_t v = 0; v < boundary.size(); ++v) {
      if (!boundary[v]) continue;
      const auto [it, first] = edge_colours_.emplace(piece.id[v], EdgeColour());
      EdgeColour& e = it->second;
      if (first || e.levelled[0] < 0) {  // (the first tile to colour it)
        e.raw = texture.vertex_raw[v], e.levelled = texture.vertex_levelled[v], e.shown = shown[v];
      } else if (texture.vertex_levelled[v][0] >= 0) {
        auto step = [](const cv::Vec3f& a, const cv::Vec3f& b) {
          return (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3;
        };
        auto bin = [](double x) { return std::clamp(static_cast<int>(x * 10), 0, 2559); };
        ++seam_raw_hist_[bin(step(texture.vertex_raw[v], e.raw))];
        ++seam_levelled_hist_[bin(step(shown[v], e.shown))];
        ++result_.tile_seam_vertices;
      }
      if (++e.seen >= piece.holders[v]) edge_colours_.erase(it);  // (every tile that holds it is done)
    }
    const std::string name = fmt::format("L{}/{}_{}", level, i, j);
    fs::create_directories(dir_ / fmt::format("L{}", level));
    if (!cv::imwrite((dir_ / (name + ".png")).string(), texture.atlas)) {
      throw IoError((dir_ / (name + ".png")).string(), "PNG write failed");
    }
    WriteTexturedObj(piece.xyz, piece.faces, texture.uv, fs::path(name).filename().string() + ".png",
                     dir_ / (name + ".obj"));
    const long faces = static_cast<long>(piece.faces.size());
    if (k == 0) {  // (the finest tiles' textures are the mesh's)
      result_.atlases.push_back(name + ".png");
      result_.textured_faces += texture.textured_faces;
      result_.charts += texture.charts;
      result_.largest_atlas_width = std::max(result_.largest_atlas_width, texture.atlas.cols);
      result_.largest_atlas_height = std::max(result_.largest_atlas_height, texture.atlas.rows);
      result_.texel_scale = std::min(result_.texel_scale, texture.texel_scale);
      seam_raw_ += texture.seam_step_raw * static_cast<double>(faces);
      seam_levelled_ += texture.seam_step_levelled * static_cast<double>(faces);
      if (preview_) preview_->Draw(piece.xyz, piece.faces, texture);
    }
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const Eigen::Vector3d& v : piece.xyz) lo = lo.cwiseMin(v + offset_), hi = hi.cwiseMax(v + offset_);
    nlohmann::json children = nlohmann::json::array();
    for (int b = 0; b < 2 && k > 0; ++b) {
      for (int a = 0; a < 2; ++a) {
        const std::pair<int, int> child(2 * i + a, 2 * j + b);
        if (written_[level + 1].count(child)) {
          children.push_back(fmt::format("L{}/{}_{}.obj", level + 1, child.first, child.second));
        }
      }
    }
    written_[level].insert({i, j});
    levels_[level].tiles.push_back({{"file", name + ".obj"},
                                    {"i", i},
                                    {"j", j},
                                    {"bounds_m", {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()}},
                                    {"faces", faces},
                                    {"textured_faces", texture.textured_faces},
                                    {"atlas_px", {texture.atlas.cols, texture.atlas.rows}},
                                    {"children", children}});
    levels_[level].faces += faces;
  }

  const TileGrid grid_;
  const PatchBuilder& build_;
  const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& to_ned_;
  const PinholeCamera& camera_;
  const std::vector<CameraView>& views_;
  const LodSettings s_;
  const Eigen::Vector3d offset_;
  const fs::path dir_;
  PreviewRenderer* preview_;
  PlyStream* ply_;
  const int top_;
  std::unique_ptr<Progress> progress_;
  std::vector<Level> levels_;                         // by level (0: the coarsest)
  std::vector<std::set<std::pair<int, int>>> written_;  // the tiles written, by level
  std::unordered_map<long, std::pair<long, int>> shared_;  // edge vertex id -> (PLY index, build tiles seen)
  // A vertex finest tiles share -> the first tile's colours there (the
  // image's, levelled, as its atlas shows it), until every tile that holds
  // it is done.
  struct EdgeColour {
    cv::Vec3f raw, levelled = cv::Vec3f(-1, -1, -1), shown;
    int seen = 0;
  };
  std::unordered_map<long, EdgeColour> edge_colours_;
  std::array<long, 2560> seam_raw_hist_{}, seam_levelled_hist_{};  // tile seam steps, 0.1 grey bins
  LodResult result_;
  double seam_raw_ = 0, seam_levelled_ = 0;
};

}  // namespace

LodResult BuildTileTree(const TileGrid& grid, const PatchBuilder& build,
                        const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& to_ned,
                        const PinholeCamera& camera, const std::vector<CameraView>& views, const LodSettings& settings,
                        const nlohmann::json& georef, const fs::path& dir, PreviewRenderer* preview, PlyStream* ply) {
  const Eigen::Vector3d offset(georef["offset_m"][0].get<double>(), georef["offset_m"][1].get<double>(),
                               georef["offset_m"][2].get<double>());
  TileTree tree(grid, build, to_ned, camera, views, settings, offset, dir, preview, ply);
  return tree.Run(georef);
}

}  // namespace seamap::mesh
