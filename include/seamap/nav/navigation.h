// Navigation samples and their interpolation at image times.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

// One navigation record in the local NED world frame.
struct NavSample {
  double time_s = 0.0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();  // north, east, depth
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();         // roll, pitch, heading (body to NED)
  double altitude_m = 0.0;                                   // NaN when unknown

  Rigid3 WorldFromVehicle() const;
};

// Interpolates a time-sorted sequence: linear position, depth and altitude,
// slerp of the attitude quaternion (heading wrap-around handled). `time_s`
// must lie within [front.time_s, back.time_s]; checked.
NavSample InterpolateNav(const std::vector<NavSample>& samples, double time_s);

}  // namespace seamap
