#include "bridge.h"

#include <algorithm>
#include <cmath>

#include <filesystem>

#include "seamap/graph/mission_graph.h"
#include "seamap/geometry/rotation.h"

namespace seamap {
namespace {

Rigid3 VehicleOf(const TrajectoryRow& r) { return Rigid3(RotationFromRollPitchHeading(r.rpy_rad), r.position_ned_m); }

// The navigation's pose at `time_s` (clamped to its span), interpolated.
Rigid3 NavigationAt(const std::vector<PosePrior>& nav, double time_s) {
  const auto after = std::lower_bound(nav.begin(), nav.end(), time_s,
                                      [](const PosePrior& p, double t) { return p.time_s < t; });
  if (after == nav.begin()) return nav.front().WorldFromVehicle();
  if (after == nav.end()) return nav.back().WorldFromVehicle();
  const PosePrior& a = *(after - 1);
  const PosePrior& b = *after;
  const double u = b.time_s > a.time_s ? (time_s - a.time_s) / (b.time_s - a.time_s) : 0.0;
  return Interpolate(a.WorldFromVehicle(), b.WorldFromVehicle(), u);
}

}  // namespace

void SetGeodetic(const LocalNedFrame* frame, TrajectoryRow* row) {
  if (!frame) return;
  const GeodeticPoint geo = frame->ToGeodetic({row->position_ned_m.x(), row->position_ned_m.y(), 0.0});
  row->has_geodetic = true;
  row->latitude_deg = geo.latitude_deg;
  row->longitude_deg = geo.longitude_deg;
}

std::vector<TrajectoryRow> WithBridgedPairs(const std::vector<TrajectoryRow>& rows,
                                            const std::vector<PosePrior>& navigation,
                                            const std::vector<SkippedPair>& skipped, const OptimizeOptions& options,
                                            const Rigid3& vehicle_from_camera, const LocalNedFrame* frame) {
  if (skipped.empty() || rows.empty() || navigation.empty() || !rows.front().has_vehicle) return rows;
  std::vector<TrajectoryRow> out = rows;
  for (const SkippedPair& s : skipped) {
    const double t = s.time_s;
    const auto next = std::lower_bound(rows.begin(), rows.end(), t,
                                       [](const TrajectoryRow& r, double time) { return r.time_s < time; });
    // The neighbours that were optimised: one at either end of the survey.
    std::vector<const TrajectoryRow*> sides;
    if (next != rows.begin()) sides.push_back(&*(next - 1));
    if (next != rows.end()) sides.push_back(&*next);
    const Rigid3 nav_t = NavigationAt(navigation, t);
    // Each neighbour's correction (optimised times the navigation's inverse), and the
    // dead-reckoning covariance of the step from it to `t`.
    std::vector<Rigid3> correction;
    std::vector<Eigen::Matrix<double, 6, 6>> dr;
    for (const TrajectoryRow* r : sides) {
      const Rigid3 nav_r = NavigationAt(navigation, r->time_s);
      correction.push_back(VehicleOf(*r) * nav_r.Inverse());
      dr.push_back(DeadReckoningCovariance(options, nav_r.Inverse() * nav_t));
    }
    const double u = sides.size() == 2 ? (t - sides[0]->time_s) / (sides[1]->time_s - sides[0]->time_s) : 0.0;
    const Rigid3 vehicle =
        (sides.size() == 2 ? Interpolate(correction[0], correction[1], u) : correction[0]) * nav_t;
    TrajectoryRow b;
    b.time_s = t;
    b.left = std::filesystem::path(s.left).filename().string();
    b.bridged = true;
    b.has_vehicle = true;
    b.position_ned_m = vehicle.translation;
    b.rpy_rad = RollPitchHeadingFromRotation(vehicle.RotationMatrix());
    b.has_camera = true;
    b.world_from_camera = vehicle * vehicle_from_camera;
    // Variances: the neighbours', interpolated, plus the bridge's: the
    // combination of the dead-reckoning steps from either side (rotation
    // first in the graph's order; the trajectory's sigmas are translation first).
    for (int k = 0; k < 6; ++k) {
      const int g = k < 3 ? k + 3 : k - 3;
      double var = 0, bridge_inverse = 0;
      for (size_t j = 0; j < sides.size(); ++j) {
        const double w = sides.size() == 2 ? (j == 0 ? 1 - u : u) : 1.0;
        var += w * sides[j]->sigma[k] * sides[j]->sigma[k];
        bridge_inverse += 1.0 / dr[j](g, g);
      }
      b.sigma[k] = std::sqrt(var + 1.0 / bridge_inverse);
    }
    SetGeodetic(frame, &b);
    out.push_back(b);
  }
  std::stable_sort(out.begin(), out.end(), [](const TrajectoryRow& a, const TrajectoryRow& b) { return a.time_s < b.time_s; });
  return out;
}

}  // namespace seamap
