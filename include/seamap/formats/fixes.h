// work/ingest/fixes.csv: the absolute position fixes (USBL/GPS) of the survey
// in local NED with their 1-sigma, the navigation filter's innovation and
// Mahalanobis distance, and whether its gate accepted them.
// Preamble "# seamap fixes v2"; columns time_s,north_m,east_m,depth_m,sigma_h_m,
// innovation_north_m,innovation_east_m,mahalanobis2,accepted.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace seamap {

struct PositionFix {
  double time_s = 0.0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();  // depth NaN when the fix has none
  double sigma_h_m = 0.0;
  bool accepted = true;
  Eigen::Vector2d innovation_ne_m = Eigen::Vector2d::Constant(NAN);  // fix minus prediction; NaN when not tested
  double mahalanobis2 = NAN;  // squared Mahalanobis distance of the innovation
};

constexpr int kFixesFormatVersion = 2;
void WriteFixes(const std::vector<PositionFix>& fixes, const std::string& path);
std::vector<PositionFix> ReadFixes(const std::string& path);

}  // namespace seamap
