// The loop-closure table (OUT/products/loops.csv): every hypothesis that
// `seamap loops` tested, with its overlap probability, the verification's
// counts, the chi-square of the measured relative pose against the
// prediction, and the decision; accepted ones carry the measured motion.
// Preamble "# seamap loops v2"; columns from,to,left_from,left_to,round,
// source (footprint: from the poses' uncertainty; appearance: from the bag
// of visual words),probability,similarity,matches,inliers,spread,chi2,
// decision,reason,tx_m,ty_m,tz_m,qw,qx,qy,qz,cov_i_j (21, upper triangle). The transform is to_in_from
// (left camera `to` in the left camera frame of `from`), the covariance over
// (rx, ry, rz, tx, ty, tz) with the rotation perturbed on the left, as in
// the odometry edges.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

struct LoopClosure {
  int from = 0, to = 0;           // pair indices, from < to
  std::string left_from, left_to; // left image file names (no folder)
  int round = 0;                  // hypothesis round (0 = from the dead-reckoned estimate)
  std::string source = "footprint";  // footprint | appearance
  double probability = NAN;       // of the footprints overlapping by the required fraction (footprint source)
  double similarity = NAN;        // of the two images' visual-word vectors, [0, 1] (appearance source)
  int matches = 0, inliers = 0;
  double spread = 0;              // inliers' spread: the area of their bounding box over the image's
  double chi2 = NAN;              // measured vs predicted relative pose (6 dof); NaN when not measured
  bool accepted = false;
  std::string reason;             // why rejected; empty when accepted
  Rigid3 to_in_from;              // measured (accepted, or measured and rejected by the gate)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
};

constexpr int kLoopsFormatVersion = 2;
void WriteLoopClosures(const std::vector<LoopClosure>& loops, const std::string& path);
std::vector<LoopClosure> ReadLoopClosures(const std::string& path);

}  // namespace seamap
