// work/ingest/fixes.csv: the absolute position fixes (USBL/GPS) of the survey
// in local NED with their 1-sigma, and whether ingest's gate accepted them.
// Preamble "# seamap fixes v1"; columns time_s,north_m,east_m,depth_m,sigma_h_m,accepted.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace seamap {

struct PositionFix {
  double time_s = 0.0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();  // depth NaN when the fix has none
  double sigma_h_m = 0.0;
  bool accepted = true;
};

constexpr int kFixesFormatVersion = 1;
void WriteFixes(const std::vector<PositionFix>& fixes, const std::string& path);
std::vector<PositionFix> ReadFixes(const std::string& path);

}  // namespace seamap
