// Pinhole camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3),
// in the OpenCV camera frame (x right, y down, z along the optical axis).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace seamap {

struct PinholeCamera {
  int width = 0;   // pixels
  int height = 0;  // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  std::array<double, 5> distortion{};     // k1 k2 p1 p2 k3 (OpenCV order)

  Eigen::Matrix3d K() const;
  bool HasDistortion() const;

  // Pixel of a point in the camera frame (z > 0 required; checked by caller).
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_camera) const;
  // Distorted pixel of normalised undistorted coordinates (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Normalised undistorted coordinates of a pixel (OpenCV's iterative
  // undistortion, run to 1e-14 convergence).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& pixel) const;
  // Undistorts many pixels at once (faster than one by one).
  std::vector<Eigen::Vector2d> UndistortMany(const std::vector<Eigen::Vector2d>& pixels) const;
  // Unit ray through a pixel, in the camera frame.
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;

  bool InImage(const Eigen::Vector2d& pixel, double margin_px = 0.0) const {
    return pixel.x() >= -0.5 + margin_px && pixel.y() >= -0.5 + margin_px &&
           pixel.x() <= width - 0.5 - margin_px && pixel.y() <= height - 0.5 - margin_px;
  }
};

// The camera matrix and the 1x5 distortion row in OpenCV's form (CV_64F).
cv::Mat CameraMatrixCv(const PinholeCamera& camera);
cv::Mat DistortionCv(const PinholeCamera& camera);

}  // namespace seamap
