#include "patch_file.h"

#include <cstring>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "seamap/core/error.h"

namespace seamap::mesh {
namespace {

constexpr char kMagic[] = "seamap patch 1\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;

template <typename T>
void Put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

void WritePatch(const SurfacePatch& p, const PointSurfaceStats& st, const fs::path& path) {
  std::string out(kMagic, kMagicSize);
  Put(&out, static_cast<int64_t>(p.xyz.size()));
  Put(&out, static_cast<int64_t>(p.faces.size()));
  Put(&out, static_cast<int64_t>(p.full_faces));
  for (const long v : {st.points_used, st.poisson_faces, st.trimmed_faces, st.surface_faces, st.faces}) {
    Put(&out, static_cast<int64_t>(v));
  }
  Put(&out, static_cast<int32_t>(st.tiles));
  for (size_t v = 0; v < p.xyz.size(); ++v) {
    for (int a = 0; a < 3; ++a) Put(&out, p.xyz[v][a]);
    Put(&out, static_cast<int64_t>(p.id[v]));
    Put(&out, p.shared_by[v]);
    for (int c = 0; c < 3; ++c) Put(&out, p.rgb[v][c]);
    Put(&out, p.sigma[v]);
  }
  for (const std::array<int, 3>& f : p.faces)
    for (const int v : f) Put(&out, static_cast<int32_t>(v));
  WriteFileAtomic(path, out);
}

SurfacePatch ReadPatch(const fs::path& path, PointSurfaceStats* st) {
  if (!fs::exists(path)) throw IoError(path.string(), "missing: the build tile's job did not finish (rerun it)");
  const std::string bytes = ReadTextFile(path);
  size_t at = 0;
  auto get = [&](auto* v) {
    if (at + sizeof(*v) > bytes.size()) {
      throw FormatError(path.string(), fmt::format("cut short at byte {} of {}", at, bytes.size()));
    }
    std::memcpy(v, bytes.data() + at, sizeof(*v));
    at += sizeof(*v);
  };
  if (bytes.compare(0, kMagicSize, kMagic) != 0) throw FormatError(path.string(), "not a seamap patch file");
  at = kMagicSize;
  int64_t n = 0, m = 0, full = 0;
  get(&n), get(&m), get(&full);
  int64_t counts[5];
  for (int64_t& c : counts) get(&c);
  int32_t tiles = 0;
  get(&tiles);
  constexpr size_t kVertex = 3 * 8 + 8 + 1 + 3 + 4, kFace = 12;
  if (n < 0 || m < 0 || bytes.size() - at != static_cast<size_t>(n) * kVertex + static_cast<size_t>(m) * kFace) {
    throw FormatError(path.string(), fmt::format("{} bytes do not hold {} vertices and {} faces", bytes.size(), n, m));
  }
  SurfacePatch p;
  p.full_faces = full;
  p.xyz.resize(n), p.id.resize(n), p.shared_by.resize(n), p.rgb.resize(n), p.sigma.resize(n);
  for (int64_t v = 0; v < n; ++v) {
    for (int a = 0; a < 3; ++a) get(&p.xyz[v][a]);
    int64_t id = 0;
    get(&id);
    p.id[v] = id;
    get(&p.shared_by[v]);
    for (int c = 0; c < 3; ++c) get(&p.rgb[v][c]);
    get(&p.sigma[v]);
  }
  p.faces.resize(m);
  for (std::array<int, 3>& f : p.faces) {
    for (int& v : f) {
      int32_t i = 0;
      get(&i);
      if (i < 0 || i >= n) throw FormatError(path.string(), fmt::format("a face's corner {} is not a vertex", i));
      v = i;
    }
  }
  if (st) {
    st->points_used = counts[0], st->poisson_faces = counts[1], st->trimmed_faces = counts[2];
    st->surface_faces = counts[3], st->faces = counts[4], st->tiles = tiles;
  }
  return p;
}

}  // namespace seamap::mesh
