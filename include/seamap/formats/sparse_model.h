// The sparse reconstruction of `seamap optimize`: the stereo pairs' poses and
// the bundle-adjusted feature points with their observations, written as
// COLMAP's text model (so that COLMAP and OpenMVS users can continue from it)
// and as a georeferenced point cloud (PLY).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/stereo_rig.h"
#include "seamap/core/fs.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

struct SparseModel {
  StereoRig rig;
  struct Image {
    std::string left, right;  // file names (no folder)
    Rigid3 world_from_left;   // world: local NED (or the first camera's frame)
  };
  std::vector<Image> images;  // one per pair
  struct Observation {
    int pair = 0;
    Eigen::Vector2d left_px, right_px;  // raw pixels, OpenCV convention (pixel centres at integers)
  };
  struct Point {
    Eigen::Vector3d world = Eigen::Vector3d::Zero();
    std::array<uint8_t, 3> rgb{{128, 128, 128}};
    double error_px = 0;  // mean reprojection error
    std::vector<Observation> track;
  };
  std::vector<Point> points;
};

// COLMAP's text model in `dir` (created; files replaced atomically):
// cameras.txt (1: left, 2: right; OPENCV, or FULL_OPENCV when k3 is set),
// images.txt (image 2k+1 the left, 2k+2 the right image of pair k; the pose
// camera-from-world; the observations as POINTS2D) and points3D.txt, in
// COLMAP's pixel convention (the image's corner at 0, so +0.5 on OpenCV's).
void WriteColmapText(const SparseModel& model, const fs::path& dir);

// The points as a binary PLY (OpenMesh; x east, y north, z up in the UTM
// zone `utm`, minus `offset` so float32 keeps millimetres; vertex colours),
// through the local NED frame `ned` of the mission (nullptr: a camera-only
// survey, the world frame's coordinates minus the offset). The offset and
// the CRS go into a sidecar JSON (`georef_path`).
void WriteSparsePly(const SparseModel& model, const LocalNedFrame* ned, const UtmZone& utm,
                    const Eigen::Vector3d& offset, const fs::path& ply_path, const fs::path& georef_path);

}  // namespace seamap
