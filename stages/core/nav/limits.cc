#include "seamap/nav/limits.h"

#include <cmath>

#include <fmt/format.h>

namespace seamap {

std::string NavLimit::Violation(double value) const {
  if (std::isnan(value)) return fmt::format("no {} (empty or NaN field)", field);
  if (value >= lo && value <= hi) return "";
  return fmt::format("{} {:g} {} outside [{:g}, {:g}]", field, value, unit, lo, hi);
}

}  // namespace seamap
