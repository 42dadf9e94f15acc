// The survey's left cameras at their optimised poses (work/optimize poses and
// rig, work/ingest images): what the orthomosaic and the mesh texture read
// their colours from.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/camera.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

struct CameraView {
  Rigid3 camera_from_world;     // world: the mission's local NED frame
  Eigen::Vector3d centre;       // the camera centre in NED
  std::string image;            // the left image (absolute path)
};

// Throws InputError when the poses and the image list disagree in length.
std::vector<CameraView> ReadLeftCameraViews(const Workspace& workspace, PinholeCamera* camera);

}  // namespace seamap
