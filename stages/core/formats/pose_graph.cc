#include "seamap/formats/pose_graph.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {

Rigid3 Planar(double x, double y, double theta) {
  return Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(x, y, 0.0));
}

double PlanarAngle(const Rigid3& pose) {
  const Eigen::Matrix3d r = pose.RotationMatrix();
  return std::atan2(r(1, 0), r(0, 0));
}

}  // namespace

PoseGraph ReadG2o(const std::string& path) {
  std::ifstream in = OpenInput(path);
  PoseGraph graph;
  int dimension = 0;  // not known until the first pose record
  std::string line;
  long number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream s(line);
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    std::vector<double> v;
    for (double x; s >> x;) v.push_back(x);
    if (!s.eof()) throw InputError(path, number, fmt::format("{}: expected numbers only", tag));
    for (double x : v) {
      if (!std::isfinite(x)) throw InputError(path, number, fmt::format("{}: non-finite value", tag));
    }
    auto expect = [&](size_t n, int d) {
      if (v.size() != n) {
        throw InputError(path, number, fmt::format("{}: expected {} numbers, found {}", tag, n, v.size()));
      }
      if (dimension != 0 && dimension != d) {
        throw InputError(path, number, fmt::format("{}: a {}-D record in a {}-D graph", tag, d, dimension));
      }
      dimension = d;
    };
    auto id = [&](double x) {
      if (x < 0 || x != std::floor(x)) throw InputError(path, number, fmt::format("{}: bad vertex id {}", tag, x));
      return static_cast<int64_t>(x);
    };
    if (tag == "VERTEX_SE2") {
      expect(4, 2);
      graph.vertices.push_back({id(v[0]), Planar(v[1], v[2], v[3])});
    } else if (tag == "VERTEX_SE3:QUAT") {
      expect(8, 3);
      const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
      if (q.norm() < 1e-9) throw InputError(path, number, "VERTEX_SE3:QUAT: zero quaternion");
      graph.vertices.push_back({id(v[0]), Rigid3(q, Eigen::Vector3d(v[1], v[2], v[3]))});
    } else if (tag == "EDGE_SE2" || tag == "EDGE_SE3:QUAT") {
      const bool planar = tag == "EDGE_SE2";
      const int n = planar ? 3 : 6;
      expect(planar ? 11 : 30, planar ? 2 : 3);
      PoseGraphEdge e;
      e.from = id(v[0]);
      e.to = id(v[1]);
      if (e.from == e.to) throw InputError(path, number, fmt::format("{}: an edge from vertex {} to itself", tag, e.from));
      size_t k = planar ? 5 : 9;
      if (planar) {
        e.to_in_from = Planar(v[2], v[3], v[4]);
      } else {
        const Eigen::Quaterniond q(v[8], v[5], v[6], v[7]);
        if (q.norm() < 1e-9) throw InputError(path, number, "EDGE_SE3:QUAT: zero quaternion");
        e.to_in_from = Rigid3(q, Eigen::Vector3d(v[2], v[3], v[4]));
      }
      e.information.setZero();
      for (int r = 0; r < n; ++r) {
        for (int c = r; c < n; ++c) e.information(r, c) = e.information(c, r) = v[k++];
      }
      graph.edges.push_back(e);
    } else if (tag == "FIX") {
      if (v.size() != 1) throw InputError(path, number, fmt::format("FIX: expected 1 number, found {}", v.size()));
      graph.fixed.push_back(id(v[0]));
    } else {
      throw InputError(path, number,
                       fmt::format("unsupported record '{}' (expected VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, "
                                   "EDGE_SE3:QUAT or FIX)",
                                   tag));
    }
  }
  if (in.bad()) throw IoError(path, "read failed");
  if (graph.edges.empty() && graph.vertices.empty()) throw InputError(path, 0, "no vertices or edges");
  graph.dimension = dimension == 0 ? 3 : dimension;
  return graph;
}

void WriteG2o(const PoseGraph& graph, const std::string& path) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  const bool planar = graph.dimension == 2;
  for (const PoseGraphVertex& v : graph.vertices) {
    const Eigen::Vector3d& t = v.pose.translation;
    if (planar) {
      out << fmt::format("VERTEX_SE2 {} {:.17g} {:.17g} {:.17g}\n", v.id, t.x(), t.y(), PlanarAngle(v.pose));
    } else {
      const Eigen::Quaterniond& q = v.pose.rotation;
      out << fmt::format("VERTEX_SE3:QUAT {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", v.id, t.x(),
                         t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    }
  }
  for (int64_t id : graph.fixed) out << "FIX " << id << "\n";
  for (const PoseGraphEdge& e : graph.edges) {
    const Eigen::Vector3d& t = e.to_in_from.translation;
    if (planar) {
      out << fmt::format("EDGE_SE2 {} {} {:.17g} {:.17g} {:.17g}", e.from, e.to, t.x(), t.y(), PlanarAngle(e.to_in_from));
    } else {
      const Eigen::Quaterniond& q = e.to_in_from.rotation;
      out << fmt::format("EDGE_SE3:QUAT {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}", e.from, e.to,
                         t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    }
    const int n = planar ? 3 : 6;
    for (int r = 0; r < n; ++r) {
      for (int c = r; c < n; ++c) out << fmt::format(" {:.17g}", e.information(r, c));
    }
    out << "\n";
  }
  file.Commit();
}

}  // namespace seamap
