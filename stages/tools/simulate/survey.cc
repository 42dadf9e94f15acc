#include "survey.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "seamap/core/error.h"
#include "seamap/geometry/rotation.h"

namespace seamap::sim {

SurveyPreset GetPreset(const std::string& name) {
  SurveyPreset p;
  p.name = name;
  if (name == "tiny") {
    // ~30 pairs at quarter resolution: for tests (seconds).
    p.lines = 2;
    p.line_length_m = 3.5;
    p.cross_lines = 1;
    p.width = 320;
    p.height = 240;
    p.focal_px = 300.0;
  } else if (name == "small") {
    p.lines = 5;
    p.line_length_m = 14.0;
    p.cross_lines = 1;
  } else if (name == "medium") {
    p.lines = 10;
    p.line_length_m = 42.0;
    p.cross_lines = 2;
  } else if (name == "large") {
    // ~5000 pairs: a dive-sized survey for the scale benchmarks.
    p.lines = 24;
    p.line_length_m = 100.0;
    p.cross_lines = 3;
  } else {
    throw OptionError("unknown preset '" + name + "' (expected tiny, small, medium or large)");
  }
  return p;
}

SurveyPath::SurveyPath(const std::vector<Eigen::Vector2d>& w, double turn_radius_m) {
  SEAMAP_CHECK(w.size() >= 2);
  const size_t n = w.size();
  // Tangent distance of the arc at each interior corner, limited by half of
  // the adjacent segments.
  std::vector<double> t(n, 0.0), radius(n, 0.0), turn(n, 0.0);
  for (size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d d1 = (w[i] - w[i - 1]).normalized(), d2 = (w[i + 1] - w[i]).normalized();
    turn[i] = std::atan2(d1.x() * d2.y() - d1.y() * d2.x(), d1.dot(d2));
    if (std::abs(turn[i]) < 1e-9) continue;
    const double half_in = (i == 1 ? 1.0 : 0.5) * (w[i] - w[i - 1]).norm();
    const double half_out = (i + 2 == n ? 1.0 : 0.5) * (w[i + 1] - w[i]).norm();
    t[i] = std::min({turn_radius_m * std::tan(std::abs(turn[i]) / 2), half_in, half_out});
    radius[i] = t[i] / std::tan(std::abs(turn[i]) / 2);
  }
  double s = 0.0;
  Eigen::Vector2d cursor = w[0];
  for (size_t i = 1; i < n; ++i) {
    const Eigen::Vector2d d = (w[i] - w[i - 1]).normalized();
    const Eigen::Vector2d line_end = w[i] - d * t[i];
    Piece line;
    line.s0 = s;
    line.start = cursor;
    line.direction = d;
    line.length = (line_end - cursor).norm();
    s += line.length;
    pieces_.push_back(line);
    if (i + 1 < n && t[i] > 0) {
      Piece arc;
      arc.arc = true;
      arc.s0 = s;
      arc.radius = radius[i];
      arc.sweep = turn[i];
      const Eigen::Vector2d left(-d.y(), d.x());
      arc.centre = line_end + (turn[i] > 0 ? 1.0 : -1.0) * radius[i] * left;
      const Eigen::Vector2d from = line_end - arc.centre;
      arc.angle0 = std::atan2(from.y(), from.x());
      arc.length = radius[i] * std::abs(turn[i]);
      s += arc.length;
      pieces_.push_back(arc);
      const Eigen::Vector2d d2 = (w[i + 1] - w[i]).normalized();
      cursor = w[i] + d2 * t[i];
    } else {
      cursor = line_end;
    }
  }
  length_ = s;
}

void SurveyPath::At(double s, Eigen::Vector2d* position, Eigen::Vector2d* tangent) const {
  s = std::clamp(s, 0.0, length_);
  size_t k = 0;
  while (k + 1 < pieces_.size() && s > pieces_[k].s0 + pieces_[k].length) ++k;
  const Piece& p = pieces_[k];
  const double u = s - p.s0;
  if (!p.arc) {
    *position = p.start + u * p.direction;
    *tangent = p.direction;
    return;
  }
  const double sign = p.sweep > 0 ? 1.0 : -1.0;
  const double a = p.angle0 + sign * u / p.radius;
  *position = p.centre + p.radius * Eigen::Vector2d(std::cos(a), std::sin(a));
  *tangent = sign * Eigen::Vector2d(-std::sin(a), std::cos(a));
}

std::vector<Eigen::Vector2d> LawnmowerWaypoints(const SurveyPreset& p, double* lead_in_m) {
  const double lead = 1.5, out = 1.5;
  const double east_last = (p.lines - 1) * p.line_spacing_m;
  std::vector<Eigen::Vector2d> w;
  w.emplace_back(-lead, 0.0);
  double north_end = 0.0;
  for (int j = 0; j < p.lines; ++j) {
    const double e = j * p.line_spacing_m;
    const bool up = j % 2 == 0;
    if (j > 0) w.emplace_back(up ? 0.0 : p.line_length_m, e);
    north_end = up ? p.line_length_m : 0.0;
    w.emplace_back(north_end, e);
  }
  // Leave the strips, then cross all of them east-west at evenly spaced northings.
  const double sign = north_end > 0 ? 1.0 : -1.0;
  w.emplace_back(north_end + sign * out, east_last);
  w.emplace_back(north_end + sign * out, east_last + out);
  bool westward = true;
  for (int k = 0; k < p.cross_lines; ++k) {
    const double n = p.line_length_m * (k + 1) / (p.cross_lines + 1);
    const double e_from = westward ? east_last + out : -out, e_to = westward ? -out : east_last + out;
    w.emplace_back(n, e_from);
    w.emplace_back(n, e_to);
    westward = !westward;
  }
  *lead_in_m = lead;
  return w;
}

TrueTrajectory::TrueTrajectory(const SurveyPath& path, const Terrain& terrain, const SurveyPreset& preset,
                               double start_time_s)
    : path_(path), terrain_(terrain), preset_(preset), t0_(start_time_s) {}

TruePose TrueTrajectory::At(double t) const {
  Eigen::Vector2d p, d;
  path_.At((t - t0_) * preset_.speed_mps, &p, &d);
  TruePose pose;
  pose.time_s = t;
  pose.position_ned_m = {p.x(), p.y(), terrain_.SmoothDepth(p.x(), p.y()) - preset_.altitude_m};
  // Small vehicle motions: yaw sway, roll and pitch oscillations.
  pose.rpy_rad = {0.02 * std::sin(2 * M_PI * t / 5.3 + 0.4), 0.015 * std::sin(2 * M_PI * t / 7.7 + 1.3),
                  WrapAngle(std::atan2(d.y(), d.x()) + 0.015 * std::sin(2 * M_PI * t / 9.1))};
  return pose;
}

Eigen::Vector3d TrueTrajectory::BodyVelocity(double t) const {
  const double h = 1e-3;
  // One-sided at the ends of the path, central inside.
  const double ta = std::max(t - h, t0_), tb = std::min(t + h, EndTime());
  const TruePose a = At(ta), b = At(tb), c = At(t);
  const Eigen::Vector3d v_world = (b.position_ned_m - a.position_ned_m) / (tb - ta);
  return RotationFromRollPitchHeading(c.rpy_rad).transpose() * v_world;
}

Eigen::Vector3d TrueTrajectory::BodyAngularVelocity(double t) const {
  const double h = 1e-3;
  const double ta = std::max(t - h, t0_), tb = std::min(t + h, EndTime());
  const Eigen::Matrix3d a = RotationFromRollPitchHeading(At(ta).rpy_rad), b = RotationFromRollPitchHeading(At(tb).rpy_rad);
  return RotationVector(Eigen::Matrix3d(a.transpose() * b)) / (tb - ta);
}

NavSimulation SimulateNavigation(const TrueTrajectory& truth, const Terrain& terrain, uint64_t seed,
                                 const UsblSpec& usbl) {
  NavSimulation nav;
  nav.usbl_sigma_m = usbl.sigma_h_m;
  std::mt19937_64 rng(seed ^ 0x9a7ull);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // Sensor error model (1-sigma).
  const double dvl_noise = 0.01, dvl_scale = 0.002 * (u01(rng) < 0.5 ? -1 : 1);
  const double compass_noise = 0.002;
  // Compass error: an uncompensated deviation that depends on the heading (so
  // that it does not cancel on the reciprocal lines of a lawnmower), a
  // constant offset and a slow drift.
  // The phase keeps the deviation's north-south difference large (|cos| > 0.87),
  // as it is for a compass calibrated on another heading.
  const double deviation = 0.012 + 0.008 * u01(rng);
  const double deviation_phase = (u01(rng) < 0.5 ? 0.0 : M_PI) + (u01(rng) - 0.5);
  const double bias0 = 0.004 * (2 * u01(rng) - 1);
  const double bias1 = 0.003, bias_period = 400.0, bias_phase = 2 * M_PI * u01(rng);
  const double attitude_noise = 0.001, depth_noise = 0.01, altitude_noise = 0.02;
  nav.sigma.velocity_mps = dvl_noise;
  // The amplitude of the slowly varying heading error: on a lawnmower the
  // deviation drifts the position by about this much per metre travelled.
  nav.sigma.heading_rad = std::sqrt(deviation * deviation + bias0 * bias0 + bias1 * bias1 + compass_noise * compass_noise);
  nav.sigma.roll_pitch_rad = 0.002;
  nav.sigma.depth_m = 0.02;

  const double dt = 0.1;
  const double t0 = truth.StartTime(), t1 = truth.EndTime();
  const TruePose start = truth.At(t0);
  // The DR starts from an initial fix with 0.5 m (1-sigma) error per axis.
  Eigen::Vector3d dr = start.position_ned_m + Eigen::Vector3d(0.5 * gauss(rng), 0.5 * gauss(rng), 0.0);
  const Eigen::Vector2d initial_error = (dr - start.position_ned_m).head<2>();
  nav.start_fix_ned = dr;
  double next_fix = t0 + usbl.period_s * (1.0 / 3.0 + (2.0 / 3.0) * u01(rng));
  for (int k = 0;; ++k) {
    const double t = t0 + k * dt;
    if (t > t1 + 1e-9) break;
    const TruePose pose = truth.At(t);
    const double bias = bias0 + bias1 * std::sin(2 * M_PI * (t - t0) / bias_period + bias_phase) +
                        deviation * std::cos(pose.rpy_rad.z() - deviation_phase);
    const Eigen::Vector3d rpy_meas(pose.rpy_rad.x() + attitude_noise * gauss(rng),
                                   pose.rpy_rad.y() + attitude_noise * gauss(rng),
                                   WrapAngle(pose.rpy_rad.z() + bias + compass_noise * gauss(rng)));
    const Eigen::Vector3d v_true = truth.BodyVelocity(t);
    // The DVL sees the velocity at its mounting point; the vehicle's DR removes the lever arm's share.
    const Eigen::Vector3d lever_velocity = truth.BodyAngularVelocity(t).cross(nav.dvl_lever_m);
    const Eigen::Vector3d v_dvl =
        (1.0 + dvl_scale) * (v_true + lever_velocity) + dvl_noise * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    const Eigen::Vector3d v_meas = v_dvl - lever_velocity;
    nav.dvl_mps.push_back(v_dvl);
    const double depth_meas = pose.position_ned_m.z() + depth_noise * gauss(rng);
    const double altitude_true = terrain.Depth(pose.position_ned_m.x(), pose.position_ned_m.y()) - pose.position_ned_m.z();
    const double altitude_meas = altitude_true + altitude_noise * gauss(rng);
    if (k > 0) {
      // Integrate the previous step's measured velocity (rectangle rule, as a DVL-aided DR does).
      const NavSample& prev = nav.dr.back();
      const Eigen::Vector3d v_world = RotationFromRollPitchHeading(prev.rpy_rad) * nav.raw.back().velocity_body_mps.value();
      dr.head<2>() += v_world.head<2>() * dt;
    }
    dr.z() = depth_meas;
    NavSample s;
    s.time_s = t;
    s.position_ned_m = dr;
    s.rpy_rad = rpy_meas;
    s.altitude_m = altitude_meas;
    nav.dr.push_back(s);

    NavRecord raw;
    raw.time_s = t;
    raw.velocity_body_mps = v_meas;
    raw.altitude_m = altitude_meas;
    raw.rpy_rad = rpy_meas;
    raw.depth_m = depth_meas;
    nav.raw.push_back(raw);

    const double drift = ((dr - pose.position_ned_m).head<2>() - initial_error).norm();
    nav.max_drift_m = std::max(nav.max_drift_m, drift);
    nav.final_drift_m = drift;

    if (t >= next_fix) {
      nav.usbl_time_s.push_back(t);
      Eigen::Vector3d fix = pose.position_ned_m + Eigen::Vector3d(nav.usbl_sigma_m * gauss(rng),
                                                                  nav.usbl_sigma_m * gauss(rng), 0.3 * gauss(rng));
      // A gross outlier (multipath): 8-20 m off in a random direction.
      const bool outlier = u01(rng) < usbl.outlier_rate;
      if (outlier) {
        const double a = 2 * M_PI * u01(rng), r = 8.0 + 12.0 * u01(rng);
        fix += Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0);
      }
      nav.usbl_ned.push_back(fix);
      nav.usbl_outlier.push_back(outlier);
      next_fix = t + usbl.period_s * (2.0 / 3.0 + (2.0 / 3.0) * u01(rng));
    }
  }
  return nav;
}

}  // namespace seamap::sim
