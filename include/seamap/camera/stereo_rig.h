// A calibrated stereo pair, its OpenCV FileStorage YAML form, and
// rectification; and an N-camera ring of monocular cameras.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "seamap/camera/camera.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

struct StereoRig {
  PinholeCamera left;
  PinholeCamera right;
  // Takes a point from the left camera frame into the right one (OpenCV R, T; metres).
  Rigid3 right_from_left;

  double BaselineM() const { return right_from_left.translation.norm(); }
};

// Reads calib/stereo.yaml (keys image_width, image_height, K1, D1, K2, D2, R, T;
// optionally image_width_right/image_height_right). Throws InputError naming
// the file and the missing or malformed key.
StereoRig ReadStereoRigYaml(const std::string& path);
// Writes the same keys (cv::FileStorage YAML), atomically.
void WriteStereoRigYaml(const StereoRig& rig, const std::string& path);
// The same keys, read from / written to an open FileStorage (`path` for messages).
StereoRig ReadStereoRigKeys(const cv::FileStorage& storage, const std::string& path);
void WriteStereoRigKeys(const StereoRig& rig, cv::FileStorage* storage);

// One camera of an N-camera ring (e.g. a Ladybug-style ring looking outwards),
// synchronised with the stereo pair: its intrinsics and its pose in the
// ring's frame (rig_from_camera takes camera coordinates into the ring's).
struct RingCamera {
  PinholeCamera camera;
  Rigid3 rig_from_camera;
};

// calib/ring.yaml (OpenCV FileStorage): camera_count, then per camera i
// (0-based) camera_i_width, camera_i_height, camera_i_K (3x3), camera_i_D
// (4 or 5 coefficients, k1 k2 p1 p2 [k3]) and camera_i_rig_T_camera (4x4,
// last row 0 0 0 1, an orthonormal rotation). Throws InputError naming the
// file and the key.
std::vector<RingCamera> ReadCameraRingYaml(const std::string& path);
void WriteCameraRingYaml(const std::vector<RingCamera>& ring, const std::string& path);

// Rectified geometry of a rig (cv::stereoRectify, zero disparity at infinity).
struct StereoRectification {
  cv::Mat R1, R2, P1, P2, Q;  // as cv::stereoRectify returns them
  PinholeCamera rectified;     // shared intrinsics of both rectified images, no distortion
  double baseline_m = 0.0;     // positive
  // left_rectified_from_left: rotation applied to the left camera frame.
  Rigid3 rect_left_from_left;
};

// alpha as in cv::stereoRectify: 0 = only valid pixels, 1 = all source pixels.
StereoRectification ComputeRectification(const StereoRig& rig, double alpha = 0.0);

// The remap tables from the raw images into the rectified geometry (CV_32FC1),
// computed once per rig and reused for every pair.
struct RectificationMaps {
  cv::Mat left_x, left_y, right_x, right_y;
};
RectificationMaps ComputeRectificationMaps(const StereoRig& rig, const StereoRectification& rectification);

// The raw (distorted) pixel of a rectified left or right image's pixel.
Eigen::Vector2d RawLeftPixel(const StereoRig& rig, const StereoRectification& rectification,
                             const Eigen::Vector2d& rectified);
Eigen::Vector2d RawRightPixel(const StereoRig& rig, const StereoRectification& rectification,
                              const Eigen::Vector2d& rectified);

// Remaps a raw pair into the rectified geometry (bilinear).
void RectifyPair(const RectificationMaps& maps, const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rectified,
                 cv::Mat* right_rectified);

}  // namespace seamap
