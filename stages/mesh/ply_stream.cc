#include "ply_stream.h"

#include <cstring>

#include <fmt/format.h>

#include "seamap/core/error.h"

namespace seamap::mesh {
namespace {

static_assert(sizeof(float) == 4 && sizeof(int32_t) == 4, "PLY float and int are 4 bytes");
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PLY is written little-endian as in memory");

template <class T>
void Put(char** at, T value) {
  std::memcpy(*at, &value, sizeof(T));
  *at += sizeof(T);
}

void CopyInto(const fs::path& from, std::ostream& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw IoError(from.string(), "cannot read the mesh's scratch file");
  to << in.rdbuf();
}

}  // namespace

PlyStream::PlyStream(const fs::path& path, const fs::path& scratch_dir)
    : vertex_path_(scratch_dir / "ply.vertices"),
      face_path_(scratch_dir / "ply.faces"),
      vertex_out_(vertex_path_, std::ios::binary | std::ios::trunc),
      face_out_(face_path_, std::ios::binary | std::ios::trunc),
      ply_(path) {
  if (!vertex_out_ || !face_out_) throw IoError(scratch_dir.string(), "cannot write the mesh's scratch files");
}

long PlyStream::AddVertex(const Eigen::Vector3f& xyz, const std::array<uint8_t, 3>& rgb, float sigma) {
  char record[19];
  char* at = record;
  for (int i = 0; i < 3; ++i) Put(&at, xyz[i]);
  for (int i = 0; i < 3; ++i) Put(&at, rgb[i]);
  Put(&at, sigma);
  vertex_out_.write(record, sizeof(record));
  return vertices_++;
}

void PlyStream::AddFace(const std::array<long, 3>& corners) {
  char record[13];
  char* at = record;
  Put(&at, uint8_t{3});
  for (const long v : corners) {
    if (v < 0 || v >= vertices_ || v > INT32_MAX) throw Error(fmt::format("mesh: PLY face corner {} is not a vertex", v));
    Put(&at, static_cast<int32_t>(v));
  }
  face_out_.write(record, sizeof(record));
  ++faces_;
}

void PlyStream::Finish() {
  vertex_out_.close();
  face_out_.close();
  if (!vertex_out_ || !face_out_) throw IoError(vertex_path_.parent_path().string(), "writing the mesh's scratch files failed");
  std::ostream& o = ply_.stream();
  o << "ply\nformat binary_little_endian 1.0\nelement vertex " << vertices_
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
       "property uchar blue\nproperty float sigma\nelement face "
    << faces_ << "\nproperty list uchar int vertex_indices\nend_header\n";
  CopyInto(vertex_path_, o);
  CopyInto(face_path_, o);
  fs::remove(vertex_path_);
  fs::remove(face_path_);
}

void PlyStream::Commit() { ply_.Commit(); }

}  // namespace seamap::mesh
