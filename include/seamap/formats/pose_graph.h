// Pose graphs in g2o's text format, which pose-graph tools read and write:
//   VERTEX_SE2 id x y theta
//   EDGE_SE2 id1 id2 dx dy dtheta I11 I12 I13 I22 I23 I33
//   VERTEX_SE3:QUAT id x y z qx qy qz qw
//   EDGE_SE3:QUAT id1 id2 dx dy dz dqx dqy dqz dqw I11 I12 .. I16 I22 .. I66
//   FIX id
// (the information matrix as its upper triangle, row by row). A file holds
// either 2-D or 3-D records; vertex lines are optional (then the optimiser
// initialises the poses).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

struct PoseGraphVertex {
  int64_t id = 0;
  Rigid3 pose;  // world_from_vertex (2-D: in the xy plane, rotation about z)
};

struct PoseGraphEdge {
  int64_t from = 0, to = 0;
  Rigid3 to_in_from;  // the measured pose of `to` in the frame of `from`
  // g2o's information matrix over its error vector: 3-D (dx, dy, dz, dqx,
  // dqy, dqz), the rotation part over the error quaternion's vector part;
  // 2-D (dx, dy, dtheta), in the top-left 3x3 block.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

struct PoseGraph {
  int dimension = 3;  // 2 or 3
  std::vector<PoseGraphVertex> vertices;  // in file order; may be empty
  std::vector<PoseGraphEdge> edges;
  std::vector<int64_t> fixed;  // FIX records
};

// Throws InputError naming the line and what was expected (an unknown record,
// too few numbers, a non-finite value, 2-D and 3-D records mixed, an edge to
// itself), IoError when the file cannot be read.
PoseGraph ReadG2o(const std::string& path);
// Atomic (temporary file, then rename); full double precision.
void WriteG2o(const PoseGraph& graph, const std::string& path);

}  // namespace seamap
