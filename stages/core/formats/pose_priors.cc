#include "seamap/formats/pose_priors.h"

#include <fmt/format.h>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

Rigid3 PosePrior::WorldFromVehicle() const { return Rigid3(RotationFromRollPitchHeading(rpy_rad), position_ned_m); }

namespace {
const char* kState[] = {"north_m", "east_m", "depth_m", "roll_rad", "pitch_rad", "heading_rad"};
}

void WritePosePriors(const std::vector<PosePrior>& priors, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("pose_priors", kPosePriorsFormatVersion) << "\n";
  s << "# state: north_m east_m depth_m roll_rad pitch_rad heading_rad (vehicle, body to local NED); "
       "cov_i_j: covariance of state i and j\n";
  s << "index,time_s,has_prior";
  for (const char* k : kState) s << ',' << k;
  s << ",altitude_m";
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) s << ",cov_" << i << '_' << j;
  s << '\n';
  for (const PosePrior& p : priors) {
    s << p.index << ',' << FormatFixed(p.time_s, 6) << ',' << (p.has_prior ? 1 : 0);
    for (int k = 0; k < 3; ++k) s << ',' << FormatNumber(p.position_ned_m[k]);
    for (int k = 0; k < 3; ++k) s << ',' << FormatNumber(p.rpy_rad[k]);
    s << ',' << FormatNumber(p.altitude_m);
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) s << ',' << FormatNumber(p.covariance(i, j));
    s << '\n';
  }
  out.Commit();
}

std::vector<PosePrior> ReadPosePriors(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "pose_priors", kPosePriorsFormatVersion);
  const int ci = csv.RequireColumn("index"), ct = csv.RequireColumn("time_s"), ch = csv.RequireColumn("has_prior"),
            ca = csv.RequireColumn("altitude_m");
  int cs[6];
  for (int k = 0; k < 6; ++k) cs[k] = csv.RequireColumn(kState[k]);
  int cc[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) cc[i][j] = csv.RequireColumn(fmt::format("cov_{}_{}", i, j));
  std::vector<PosePrior> priors;
  while (csv.Next()) {
    PosePrior p;
    p.index = static_cast<int>(csv.Integer(ci));
    p.time_s = csv.Double(ct);
    p.has_prior = csv.Integer(ch) != 0;
    for (int k = 0; k < 3; ++k) p.position_ned_m[k] = csv.Double(cs[k]);
    for (int k = 0; k < 3; ++k) p.rpy_rad[k] = csv.Double(cs[k + 3]);
    p.altitude_m = csv.OptionalDouble(ca).value_or(std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) p.covariance(i, j) = p.covariance(j, i) = csv.Double(cc[i][j]);
    if (p.index != static_cast<int>(priors.size())) csv.Fail("expected index " + std::to_string(priors.size()));
    priors.push_back(p);
  }
  return priors;
}

}  // namespace seamap
