#include "seamap/formats/sparse_model.h"

#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"

namespace seamap {

namespace {

std::string CameraLine(int id, const PinholeCamera& c) {
  const auto& d = c.distortion;
  // COLMAP puts the image's corner at 0: OpenCV's principal point + 0.5.
  if (d[4] == 0.0) {
    return fmt::format("{} OPENCV {} {} {} {} {} {} {} {} {} {}\n", id, c.width, c.height, c.fx, c.fy, c.cx + 0.5,
                       c.cy + 0.5, d[0], d[1], d[2], d[3]);
  }
  return fmt::format("{} FULL_OPENCV {} {} {} {} {} {} {} {} {} {} {} 0 0 0\n", id, c.width, c.height, c.fx, c.fy,
                     c.cx + 0.5, c.cy + 0.5, d[0], d[1], d[2], d[3], d[4]);
}

}  // namespace

void WriteColmapText(const SparseModel& model, const fs::path& dir) {
  fs::create_directories(dir);
  // Each image's observations, in order: (point id, pixel).
  std::vector<std::vector<std::pair<size_t, Eigen::Vector2d>>> seen(2 * model.images.size());
  std::vector<std::vector<std::pair<size_t, size_t>>> tracks(model.points.size());  // (image id, point2d index)
  for (size_t p = 0; p < model.points.size(); ++p) {
    for (const SparseModel::Observation& o : model.points[p].track) {
      if (o.pair < 0 || static_cast<size_t>(o.pair) >= model.images.size()) {
        throw Error(fmt::format("sparse model: point {} observed in pair {} of {}", p, o.pair, model.images.size()));
      }
      for (int side = 0; side < 2; ++side) {
        auto& list = seen[2 * o.pair + side];
        tracks[p].emplace_back(2 * o.pair + side + 1, list.size());
        list.emplace_back(p, side == 0 ? o.left_px : o.right_px);
      }
    }
  }
  AtomicFile cameras(dir / "cameras.txt"), images(dir / "images.txt"), points(dir / "points3D.txt");
  cameras.stream() << "# seamap: the stereo rig (1: left, 2: right)\n# CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                   << CameraLine(1, model.rig.left) << CameraLine(2, model.rig.right);
  auto& s = images.stream();
  s << "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME (camera from world)\n# POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (size_t k = 0; k < model.images.size(); ++k) {
    const Rigid3 left_from_world = model.images[k].world_from_left.Inverse();
    const Rigid3 right_from_world = model.rig.right_from_left * left_from_world;
    for (int side = 0; side < 2; ++side) {
      const Rigid3& t = side == 0 ? left_from_world : right_from_world;
      s << 2 * k + side + 1 << ' ' << FormatNumber(t.rotation.w()) << ' ' << FormatNumber(t.rotation.x()) << ' '
        << FormatNumber(t.rotation.y()) << ' ' << FormatNumber(t.rotation.z()) << ' ' << FormatNumber(t.translation.x())
        << ' ' << FormatNumber(t.translation.y()) << ' ' << FormatNumber(t.translation.z()) << ' ' << side + 1 << ' '
        << (side == 0 ? model.images[k].left : model.images[k].right) << '\n';
      bool first = true;
      for (const auto& [p, px] : seen[2 * k + side]) {
        s << (first ? "" : " ") << FormatFixed(px.x() + 0.5, 3) << ' ' << FormatFixed(px.y() + 0.5, 3) << ' ' << p + 1;
        first = false;
      }
      s << '\n';
    }
  }
  auto& q = points.stream();
  q << "# POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  for (size_t p = 0; p < model.points.size(); ++p) {
    const SparseModel::Point& pt = model.points[p];
    q << p + 1 << ' ' << FormatNumber(pt.world.x()) << ' ' << FormatNumber(pt.world.y()) << ' '
      << FormatNumber(pt.world.z()) << ' ' << int(pt.rgb[0]) << ' ' << int(pt.rgb[1]) << ' ' << int(pt.rgb[2]) << ' '
      << FormatFixed(pt.error_px, 4);
    for (const auto& [image, index] : tracks[p]) q << ' ' << image << ' ' << index;
    q << '\n';
  }
  cameras.Commit();
  images.Commit();
  points.Commit();
}

void WriteSparsePly(const SparseModel& model, const LocalNedFrame* ned, const UtmZone& utm,
                    const Eigen::Vector3d& offset, const fs::path& ply_path, const fs::path& georef_path) {
  using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;
  Mesh mesh;
  mesh.request_vertex_colors();
  for (const SparseModel::Point& p : model.points) {
    Eigen::Vector3d local = p.world - offset;
    if (ned) {
      const GeodeticPoint g = ned->ToGeodetic(p.world);
      const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, utm);
      local = Eigen::Vector3d(en.x(), en.y(), g.height_m) - offset;
    }
    const auto v = mesh.add_vertex(Mesh::Point(static_cast<float>(local.x()), static_cast<float>(local.y()),
                                               static_cast<float>(local.z())));
    mesh.set_color(v, Mesh::Color(p.rgb[0], p.rgb[1], p.rgb[2]));
  }
  AtomicFile ply(ply_path), georef(georef_path);
  const OpenMesh::IO::Options options = OpenMesh::IO::Options::Binary | OpenMesh::IO::Options::VertexColor;
  if (!OpenMesh::IO::write_mesh(mesh, ply.stream(), ".ply", options)) throw IoError(ply_path.string(), "PLY write failed");
  const nlohmann::json j =
      ned ? nlohmann::json{{"crs", fmt::format("EPSG:{}", utm.Epsg())},
                           {"crs_name", "WGS 84 / UTM zone " + utm.Name()},
                           {"offset_m", {offset.x(), offset.y(), offset.z()}},
                           {"axes", "x easting, y northing, z ellipsoidal height (m, up); add offset_m for the CRS"},
                           {"points", model.points.size()}}
          : nlohmann::json{{"crs", "none"},
                           {"offset_m", {offset.x(), offset.y(), offset.z()}},
                           {"axes", "the first left camera's frame (m); add offset_m"},
                           {"points", model.points.size()}};
  georef.stream() << j.dump(2) << '\n';
  ply.Commit();
  georef.Commit();
}

}  // namespace seamap
