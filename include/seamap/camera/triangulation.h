// Stereo triangulation with first-order (Jacobian) propagation of pixel noise.
#pragma once

#include <Eigen/Core>

#include "seamap/camera/camera.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

struct TriangulatedPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();              // metres, in the reference camera frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();         // m^2
  bool valid = false;                                           // false: non-positive disparity / behind camera
};

// Rectified pair with shared intrinsics `camera` (no distortion) and baseline
// `baseline_m`: the left pixel (u_left, v) and the right column u_right, each
// with isotropic pixel noise `sigma_px`. Point in the left rectified frame.
TriangulatedPoint TriangulateRectified(const PinholeCamera& camera, double baseline_m, const Eigen::Vector2d& left_px,
                                       double right_u_px, double sigma_px);

// General two-view case: raw (distorted) pixels seen by two calibrated
// cameras with `right_from_left`. Maximum-likelihood triangulation: a linear
// (DLT) start refined in Ceres on the reprojection error in both images;
// covariance sigma_px^2 (J^T J)^-1 at the optimum. Invalid when the point is
// behind either camera or the geometry is degenerate.
TriangulatedPoint TriangulateTwoView(const PinholeCamera& left, const PinholeCamera& right,
                                     const Rigid3& right_from_left, const Eigen::Vector2d& left_px,
                                     const Eigen::Vector2d& right_px, double sigma_px);

}  // namespace seamap
