// The physical range of each navigation field, declared once for every
// reader: a value outside it, or none where one is required, marks a damaged
// record, which is skipped with a warning that names it, never a NaN or an
// absurd value that propagates into the solution.
#pragma once

#include <string>

namespace seamap {

struct NavLimit {
  const char* field;  // as messages name it
  const char* unit;   // of lo, hi and the value Violation takes
  double lo, hi;      // closed range

  // "" when `value` is finite and in [lo, hi]; else what is wrong, as
  // "heading 999.99 deg outside [-360, 360]" or "no heading (empty or NaN field)".
  std::string Violation(double value) const;
};

namespace nav_limits {
// Attitude, body to NED: roll and pitch as sensors report them; a heading in
// either convention ([0, 360) or (-180, 180]), with one turn of margin.
inline constexpr NavLimit kRoll{"roll", "deg", -180, 180};
inline constexpr NavLimit kPitch{"pitch", "deg", -90, 90};
inline constexpr NavLimit kHeading{"heading", "deg", -360, 360};
// Depth below the sea surface: the deepest trench to the highest land (a
// land vehicle's depth is minus its elevation).
inline constexpr NavLimit kDepth{"depth", "m", -9000, 11500};
// Height above the seabed (DVL range): what any DVL can measure.
inline constexpr NavLimit kAltitude{"altitude", "m", 0, 1000};
// A DVL velocity component (vehicle or earth axes): faster than any survey vehicle.
inline constexpr NavLimit kVelocity{"velocity", "m/s", -30, 30};
inline constexpr NavLimit kLatitude{"latitude", "deg", -90, 90};
inline constexpr NavLimit kLongitude{"longitude", "deg", -180, 360};
// A position fix's 1-sigma per horizontal axis.
inline constexpr NavLimit kFixSigma{"fix sigma", "m", 1e-6, 10000};
}  // namespace nav_limits

}  // namespace seamap
