// Ceres cost of a 3D point seen by a calibrated camera: the pixel residual
// (projected - observed) of a point given in a reference frame. Include only
// where Ceres is used (its headers are heavy).
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include "seamap/camera/camera.h"
#include "seamap/camera/projection.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

struct ReprojectionCost {
  ReprojectionCost(const PinholeCamera& camera, const Rigid3& camera_from_reference, const Eigen::Vector2d& observed_px)
      : camera_(camera), camera_from_reference_(camera_from_reference), observed_(observed_px) {}

  // point: 3 parameters, the point in the reference frame (m); residual: 2 (px).
  template <typename T>
  bool operator()(const T* point, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p(point[0], point[1], point[2]);
    const Eigen::Matrix<T, 3, 1> q = camera_from_reference_.rotation.cast<T>() * p +
                                     camera_from_reference_.translation.cast<T>();
    if (q.z() <= T(0)) return false;
    T u, v;
    DistortAndScale(camera_.fx, camera_.fy, camera_.cx, camera_.cy, camera_.distortion, q.x() / q.z(), q.y() / q.z(),
                    &u, &v);
    residual[0] = u - T(observed_.x());
    residual[1] = v - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const PinholeCamera& camera, const Rigid3& camera_from_reference,
                                     const Eigen::Vector2d& observed_px) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3>(
        new ReprojectionCost(camera, camera_from_reference, observed_px));
  }

 private:
  PinholeCamera camera_;
  Rigid3 camera_from_reference_;
  Eigen::Vector2d observed_;
};

}  // namespace seamap
