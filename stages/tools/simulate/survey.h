// The simulated survey: presets, the lawnmower-with-cross-lines path, the true
// vehicle trajectory (terrain following) and the navigation sensors.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/formats/mission.h"
#include "seamap/nav/navigation.h"
#include "seamap/simulate/simulate.h"
#include "terrain.h"

namespace seamap::sim {

struct SurveyPreset {
  std::string name;
  int lines = 2;               // lawnmower strips (along north)
  double line_length_m = 5.0;
  double line_spacing_m = 1.5; // strips overlap 20-40 % at the nominal altitude
  int cross_lines = 1;         // east-west lines over all strips (revisits)
  double speed_mps = 0.5;
  double image_period_s = 1.0;
  int width = 640, height = 480;
  double focal_px = 600.0;
  double altitude_m = 2.2;     // vehicle above the (smoothed) seafloor; camera ~2 m
};

// tiny | small | medium | large; throws OptionError for another name.
SurveyPreset GetPreset(const std::string& name);

// A 2-D path (x = north, y = east) of straight segments joined by circular
// arcs, parametrised by arc length.
class SurveyPath {
 public:
  SurveyPath(const std::vector<Eigen::Vector2d>& waypoints, double turn_radius_m);
  double Length() const { return length_; }
  // Position and unit tangent at arc length s (clamped to [0, Length()]).
  void At(double s, Eigen::Vector2d* position, Eigen::Vector2d* tangent) const;

 private:
  struct Piece {
    bool arc = false;
    double s0 = 0, length = 0;
    Eigen::Vector2d start = Eigen::Vector2d::Zero(), direction = Eigen::Vector2d::UnitX();  // line
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // arc
    double radius = 0, angle0 = 0, sweep = 0;
  };
  std::vector<Piece> pieces_;
  double length_ = 0;
};

// Waypoints of the preset's lawnmower with cross lines, and the arc length at
// which imaging starts (the vehicle is on line 0).
std::vector<Eigen::Vector2d> LawnmowerWaypoints(const SurveyPreset& preset, double* lead_in_m);

struct TruePose {
  double time_s = 0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
};

class TrueTrajectory {
 public:
  TrueTrajectory(const SurveyPath& path, const Terrain& terrain, const SurveyPreset& preset, double start_time_s);
  TruePose At(double time_s) const;
  // Body-frame velocity (central difference of the exact trajectory).
  Eigen::Vector3d BodyVelocity(double time_s) const;
  // Body-frame angular velocity (rad/s, from the attitude's central difference).
  Eigen::Vector3d BodyAngularVelocity(double time_s) const;
  double StartTime() const { return t0_; }
  double EndTime() const { return t0_ + path_.Length() / preset_.speed_mps; }

 private:
  const SurveyPath& path_;
  const Terrain& terrain_;
  SurveyPreset preset_;
  double t0_;
};

// Navigation as the vehicle logged it: dead reckoning from noisy DVL velocities
// and a compass with a slowly varying bias, accurate depth/roll/pitch, sparse
// USBL fixes; plus the raw sensor streams.
struct NavSimulation {
  std::vector<NavSample> dr;   // dead-reckoned solution in local NED (10 Hz)
  // The sensors at the same instants: attitude, depth, altitude, and the DVL's
  // measured velocity at the vehicle origin (velocity_body_mps).
  std::vector<NavRecord> raw;
  // What the DVL itself measures: velocity over ground at its mounting point, vehicle axes.
  std::vector<Eigen::Vector3d> dvl_mps;
  Eigen::Vector3d dvl_lever_m = Eigen::Vector3d(0.3, 0.0, 0.4);  // DVL in the vehicle frame
  std::vector<Eigen::Vector3d> usbl_ned;  // fix positions (NED, noisy)
  std::vector<double> usbl_time_s;
  std::vector<bool> usbl_outlier;         // fixes with a gross error (acoustic multipath)
  double usbl_sigma_m = 1.5;
  Eigen::Vector3d start_fix_ned = Eigen::Vector3d::Zero();  // the surface fix the DR starts from (0.5 m error)
  NavSigma sigma;                      // what the sensors' noise is (goes into mission.yaml)
  double final_drift_m = 0, max_drift_m = 0;  // DR horizontal error growth (without the initial offset)
};

NavSimulation SimulateNavigation(const TrueTrajectory& truth, const Terrain& terrain, uint64_t seed,
                                 const UsblSpec& usbl);

}  // namespace seamap::sim
