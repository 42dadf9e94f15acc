// work/ingest/pose_priors.csv: the navigation prior of the vehicle pose at each
// image pair, in local NED, with its 6x6 covariance over the state
// (north_m, east_m, depth_m, roll_rad, pitch_rad, heading_rad).
// Preamble "# seamap pose_priors v1"; 21 upper-triangle columns cov_i_j.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct PosePrior {
  int index = 0;
  double time_s = 0.0;
  bool has_prior = true;  // false for camera-only surveys: no navigation information
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  double altitude_m = 0.0;  // NaN when unknown
  Matrix6d covariance = Matrix6d::Zero();

  Rigid3 WorldFromVehicle() const;
};

constexpr int kPosePriorsFormatVersion = 1;
void WritePosePriors(const std::vector<PosePrior>& priors, const std::string& path);
std::vector<PosePrior> ReadPosePriors(const std::string& path);

}  // namespace seamap
