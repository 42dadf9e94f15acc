// The visual odometry stage's files (OUT/work/odometry):
//  - edges.csv: the relative motion between consecutive pairs. Preamble
//    "# seamap odometry_edges v1"; columns from,to,time_from_s,time_to_s,
//    status,reason,method,features,matches,inliers,tx_m,ty_m,tz_m,qw,qx,qy,qz,
//    cov_i_j (21, upper triangle),nav_chi2. The transform is to_in_from
//    (left camera `to` in the left camera frame of `from`: x_from = T x_to);
//    the covariance is over (rx, ry, rz, tx, ty, tz): a rotation perturbation
//    on the left (R = Exp(r) R_hat, rad) and the translation (m).
//  - tracks.csv: every observation of every feature track. Preamble
//    "# seamap feature_tracks v1"; columns track,pair,u_left_px,v_left_px,
//    u_right_px,v_right_px in the raw (distorted) images.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

enum class EdgeStatus { kOk, kFailed, kInconsistent };
const char* EdgeStatusName(EdgeStatus status);  // "ok", "failed", "inconsistent"

struct OdometryEdge {
  int from = 0, to = 1;
  double time_from_s = 0.0, time_to_s = 0.0;
  EdgeStatus status = EdgeStatus::kOk;
  std::string reason;  // why failed or inconsistent; empty when ok
  std::string method;  // e.g. "klt+ml3d"
  int features = 0, matches = 0, inliers = 0;
  Rigid3 to_in_from;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  double nav_chi2 = NAN;  // squared Mahalanobis distance from the navigation prior's motion; NaN without one
};

struct TrackObservation {
  int64_t track = 0;
  int pair = 0;
  double u_left_px = 0, v_left_px = 0, u_right_px = 0, v_right_px = 0;
};

constexpr int kOdometryEdgesFormatVersion = 1;
constexpr int kFeatureTracksFormatVersion = 1;
void WriteOdometryEdges(const std::vector<OdometryEdge>& edges, const std::string& path);
std::vector<OdometryEdge> ReadOdometryEdges(const std::string& path);
void WriteFeatureTracks(const std::vector<TrackObservation>& observations, const std::string& path);
std::vector<TrackObservation> ReadFeatureTracks(const std::string& path);

}  // namespace seamap
