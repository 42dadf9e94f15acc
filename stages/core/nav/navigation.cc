#include "seamap/nav/navigation.h"

#include <algorithm>

#include "seamap/core/error.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

Rigid3 NavSample::WorldFromVehicle() const { return Rigid3(RotationFromRollPitchHeading(rpy_rad), position_ned_m); }

NavSample InterpolateNav(const std::vector<NavSample>& samples, double time_s) {
  SEAMAP_CHECK(!samples.empty());
  SEAMAP_CHECK(time_s >= samples.front().time_s && time_s <= samples.back().time_s);
  auto it = std::lower_bound(samples.begin(), samples.end(), time_s,
                             [](const NavSample& s, double t) { return s.time_s < t; });
  if (it == samples.begin()) return samples.front();
  const NavSample& b = *it;
  const NavSample& a = *(it - 1);
  const double t = (time_s - a.time_s) / (b.time_s - a.time_s);
  NavSample out;
  out.time_s = time_s;
  out.position_ned_m = (1.0 - t) * a.position_ned_m + t * b.position_ned_m;
  out.altitude_m = (1.0 - t) * a.altitude_m + t * b.altitude_m;
  const Eigen::Quaterniond qa(RotationFromRollPitchHeading(a.rpy_rad));
  const Eigen::Quaterniond qb(RotationFromRollPitchHeading(b.rpy_rad));
  out.rpy_rad = RollPitchHeadingFromRotation(qa.slerp(t, qb).toRotationMatrix());
  return out;
}

}  // namespace seamap
