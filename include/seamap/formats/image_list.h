// work/ingest/images.csv: the stereo pairs of the survey, in time order.
// Preamble "# seamap images v2"; columns index,time_s,left,right (absolute
// paths), then the pair's own camera mount when the camera moves on the
// vehicle (pan/tilt unit): mount_x_m,mount_y_m,mount_z_m,mount_qw,mount_qx,
// mount_qy,mount_qz (vehicle_from_camera; empty = the rig's fixed mount).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "seamap/geometry/rigid3.h"

namespace seamap {

struct ImagePair {
  int index = 0;
  double time_s = 0.0;
  std::string left;                           // absolute path
  std::string right;                          // absolute path
  std::optional<Rigid3> vehicle_from_camera;  // per-pair mount (pan/tilt); nullopt = the rig's

  // This pair's left camera in the vehicle frame.
  const Rigid3& VehicleFromCamera(const Rigid3& rig_vehicle_from_camera) const {
    return vehicle_from_camera ? *vehicle_from_camera : rig_vehicle_from_camera;
  }
};

constexpr int kImageListFormatVersion = 2;
void WriteImageList(const std::vector<ImagePair>& pairs, const std::string& path);
std::vector<ImagePair> ReadImageList(const std::string& path);

// work/ingest/ring_images.csv: the camera ring's images of each stereo pair
// (same index as images.csv). Preamble "# seamap ring_images v1"; columns
// index,time_s,cam0..cam{N-1} (absolute paths).
struct RingFrame {
  int index = 0;
  double time_s = 0.0;
  std::vector<std::string> images;  // absolute paths, one per ring camera
};
constexpr int kRingImageListFormatVersion = 1;
void WriteRingImageList(const std::vector<RingFrame>& frames, const std::string& path);
std::vector<RingFrame> ReadRingImageList(const std::string& path);

// work/ingest/skipped_images.json: the pairs ingest left out because an image
// was bad (ingest.on_bad_image: skip), in time order: {"format": "seamap
// skipped_images v1", "skipped": [{"source", "line", "time_s", "image",
// "why", "north_m", "east_m"}]}, the position being the navigation's at the
// pair's time (null without navigation), for the report's plan view.
struct SkippedPair {
  std::string source;  // the file that listed the pair (the image index)
  long line = 0;       // its line there (0: not from a file)
  double time_s = 0.0;
  std::string image, why;  // the bad image, and what is wrong with it
  std::optional<Eigen::Vector2d> north_east_m;
  std::string left;  // the pair's left image (its name in the trajectory product)
};
constexpr int kSkippedImagesFormatVersion = 2;
void WriteSkippedPairs(const std::vector<SkippedPair>& skipped, const std::string& path);
std::vector<SkippedPair> ReadSkippedPairs(const std::string& path);

}  // namespace seamap
