// The survey's binary PLY written a tile at a time: vertices and faces go
// to two scratch files as they come, and the PLY (header, then both) is put
// together at the end, so that memory does not grow with the survey.
// (OpenMesh's and PCL's writers need the whole mesh in memory.) The layout
// is the one OpenMesh wrote before: x y z (float32), red green blue (uint8),
// sigma (float32), then faces as "list uchar int vertex_indices".
#pragma once

#include <array>
#include <cstdint>
#include <fstream>

#include <Eigen/Core>

#include "seamap/core/fs.h"

namespace seamap::mesh {

class PlyStream {
 public:
  // The PLY goes to `path` (held back: see Commit); the scratch files live
  // in `scratch_dir`, an existing folder the caller removes.
  PlyStream(const fs::path& path, const fs::path& scratch_dir);
  PlyStream(const PlyStream&) = delete;
  PlyStream& operator=(const PlyStream&) = delete;

  // Returns the vertex's index.
  long AddVertex(const Eigen::Vector3f& xyz, const std::array<uint8_t, 3>& rgb, float sigma);
  void AddFace(const std::array<long, 3>& corners);
  long vertices() const { return vertices_; }
  long faces() const { return faces_; }

  // Puts the PLY together under its temporary name (IoError on failure);
  // Commit() then renames it into place.
  void Finish();
  void Commit();

 private:
  fs::path vertex_path_, face_path_;
  std::ofstream vertex_out_, face_out_;
  AtomicFile ply_;
  long vertices_ = 0, faces_ = 0;
};

}  // namespace seamap::mesh
