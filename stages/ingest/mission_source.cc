// The documented mission folder: mission.yaml, nav.csv, usbl.csv, index.csv.
#include <cmath>
#include <algorithm>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/formats/mission.h"
#include "seamap/nav/navigation.h"
#include "sources.h"

namespace seamap::ingest {
namespace {

constexpr double kGateChi2 = 13.82;  // chi-square, 2 dof, 0.999

}  // namespace

Survey LoadMission(const fs::path& folder, const IngestOptions& options) {
  const fs::path yaml = folder / "mission.yaml";
  const MissionDescription m = ReadMissionYaml(yaml);
  Survey survey;
  survey.info = GeoreferencedInfo(m.name, MissionSource::kMission, folder, m.origin, yaml);
  survey.rig.stereo = ReadStereoRigYaml(m.calibration.string());
  survey.rig.vehicle_from_camera = m.VehicleFromCamera();
  survey.inputs = {yaml, m.calibration, m.nav_solution, m.index};

  const LocalNedFrame frame(m.origin);
  const std::vector<NavRecord> nav = ReadNavCsv(m.nav_solution);
  std::vector<NavSample> samples(nav.size());
  std::vector<double> distance(nav.size(), 0.0);  // dead-reckoned path length
  for (size_t k = 0; k < nav.size(); ++k) {
    samples[k].time_s = nav[k].time_s;
    samples[k].position_ned_m = frame.ToNed({nav[k].latitude_deg, nav[k].longitude_deg, 0.0});
    samples[k].position_ned_m.z() = nav[k].depth_m;
    samples[k].rpy_rad = nav[k].rpy_rad;
    samples[k].altitude_m = nav[k].altitude_m;
    if (k > 0) {
      distance[k] = distance[k - 1] + (samples[k].position_ned_m - samples[k - 1].position_ned_m).head<2>().norm();
    }
  }
  auto distance_at = [&](double t) {
    auto it = std::lower_bound(samples.begin(), samples.end(), t, [](const NavSample& s, double v) { return s.time_s < v; });
    if (it == samples.begin()) return distance.front();
    if (it == samples.end()) return distance.back();
    const size_t k = it - samples.begin();
    const double u = (t - samples[k - 1].time_s) / (samples[k].time_s - samples[k - 1].time_s);
    return (1 - u) * distance[k - 1] + u * distance[k];
  };

  const std::vector<IndexRecord> index = ReadImageIndex(m.index);
  const fs::path image_dir = m.index.parent_path();
  for (const IndexRecord& r : index) {
    if (r.time_s < samples.front().time_s || r.time_s > samples.back().time_s) {
      throw InputError(m.index.string(), r.line,
                       fmt::format("image time {:.6f} is outside the navigation span [{:.6f}, {:.6f}] of {}", r.time_s,
                                   samples.front().time_s, samples.back().time_s, m.nav_solution.string()));
    }
  }

  std::vector<FixRecord> fixes;
  if (m.fixes) {
    survey.inputs.push_back(*m.fixes);
    fixes = ReadFixesCsv(*m.fixes);
  }
  // Forward filter of the horizontal offset (truth - dead reckoning): the
  // variance grows as (drift * distance since the last fix)^2 and each fix
  // updates it; fixes more than 3.7 sigma away (chi-square 2 dof, 0.999) are rejected.
  const double drift = std::isnan(options.drift_per_m) ? m.sigma.heading_rad : options.drift_per_m;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  double variance = options.initial_sigma_h_m * options.initial_sigma_h_m;
  double distance_at_update = distance.front();
  size_t next_fix = 0;
  auto predicted = [&](double d) { return variance + std::pow(drift * (d - distance_at_update), 2); };
  for (size_t i = 0; i < index.size(); ++i) {
    const double t = index[i].time_s;
    while (options.use_fixes && next_fix < fixes.size() && fixes[next_fix].time_s <= t) {
      const FixRecord& f = fixes[next_fix++];
      if (f.time_s < samples.front().time_s) continue;
      const double d = distance_at(f.time_s);
      const double p = predicted(d);
      const Eigen::Vector2d z = frame.ToNed({f.latitude_deg, f.longitude_deg, 0.0}).head<2>() -
                                (InterpolateNav(samples, f.time_s).position_ned_m.head<2>() + offset);
      const double s = p + f.sigma_h_m * f.sigma_h_m;
      PositionFix fix;
      fix.time_s = f.time_s;
      fix.position_ned_m = frame.ToNed({f.latitude_deg, f.longitude_deg, 0.0});
      fix.position_ned_m.z() = f.depth_m;
      fix.sigma_h_m = f.sigma_h_m;
      fix.accepted = z.squaredNorm() / s <= kGateChi2;
      survey.fixes.push_back(fix);
      if (!fix.accepted) {
        ++survey.num_fixes_rejected;
        spdlog::warn("{}: fix at {:.3f} s is {:.1f} m from the dead-reckoned track (gate {:.1f} m): rejected",
                     m.fixes->string(), f.time_s, z.norm(), std::sqrt(kGateChi2 * s));
        continue;
      }
      const double gain = p / s;
      offset += gain * z;
      variance = (1 - gain) * p;
      distance_at_update = d;
      ++survey.num_fixes_used;
    }
    const NavSample s = InterpolateNav(samples, t);
    PosePrior prior;
    prior.index = static_cast<int>(i);
    prior.time_s = t;
    prior.position_ned_m = s.position_ned_m;
    prior.position_ned_m.head<2>() += offset;
    prior.rpy_rad = s.rpy_rad;
    prior.altitude_m = s.altitude_m;
    const double var_h = predicted(distance_at(t));
    prior.covariance.diagonal() << var_h, var_h, std::pow(m.sigma.depth_m, 2), std::pow(m.sigma.roll_pitch_rad, 2),
        std::pow(m.sigma.roll_pitch_rad, 2), std::pow(m.sigma.heading_rad, 2);
    survey.priors.push_back(prior);
    survey.pairs.push_back({static_cast<int>(i), t, (image_dir / index[i].left).string(), (image_dir / index[i].right).string()});
    survey.pair_lines.push_back(index[i].line);
  }
  survey.pair_source = m.index.string();
  survey.distance_m = distance_at(index.back().time_s) - distance_at(index.front().time_s);
  return survey;
}

}  // namespace seamap::ingest
