// work/ingest/rig.yaml: the stereo calibration (OpenCV FileStorage keys of
// calib/stereo.yaml) plus the pose of the left camera in the vehicle frame.
#pragma once

#include <string>

#include "seamap/camera/stereo_rig.h"

namespace seamap {

struct RigFile {
  static constexpr int kFormatVersion = 1;
  StereoRig stereo;
  Rigid3 vehicle_from_camera;  // left camera in the vehicle body frame
};

void WriteRigFile(const RigFile& rig, const std::string& path);
RigFile ReadRigFile(const std::string& path);

}  // namespace seamap
