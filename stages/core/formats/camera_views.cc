#include "seamap/formats/camera_views.h"

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"

namespace seamap {

std::vector<CameraView> ReadLeftCameraViews(const Workspace& workspace, PinholeCamera* camera) {
  const RigFile rig = ReadRigFile(workspace.Optimize().Rig().string());
  const std::vector<ImagePair> pairs = ReadImageList(workspace.Ingest().Images().string());
  const std::vector<PosePrior> poses = ReadPosePriors(workspace.Optimize().Poses().string());
  if (poses.size() != pairs.size()) {
    throw InputError(workspace.Optimize().Poses().string(), 0,
                     fmt::format("{} poses for {} pairs", poses.size(), pairs.size()));
  }
  *camera = rig.stereo.left;
  std::vector<CameraView> views;
  views.reserve(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    const Rigid3 world_from_left = poses[k].WorldFromVehicle() * pairs[k].VehicleFromCamera(rig.vehicle_from_camera);
    views.push_back({world_from_left.Inverse(), world_from_left.translation, pairs[k].left});
  }
  return views;
}

}  // namespace seamap
