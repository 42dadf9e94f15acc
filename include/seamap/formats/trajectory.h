// The trajectory product (OUT/products/trajectory.csv + trajectory.geojson), one
// row per image pair; also the simulator's ground truth (gt/trajectory.csv).
// Columns: time_s,left,latitude_deg,longitude_deg,north_m,east_m,depth_m,
// roll_rad,pitch_rad,heading_rad,cam_x_m,cam_y_m,cam_z_m,cam_qw,cam_qx,cam_qy,
// cam_qz,sigma_north_m,sigma_east_m,sigma_depth_m,sigma_roll_rad,
// sigma_pitch_rad,sigma_heading_rad,bridged. Empty fields mean "unknown".
// bridged (0 or 1; absent in version 1 files: 0) marks a pair that ingest
// skipped for a bad image: its pose is the navigation's at its time,
// corrected as its neighbours were, with sigmas that include the gap.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

class LocalNedFrame;

struct TrajectoryRow {
  double time_s = 0.0;
  std::string left;  // left image file name (no folder)
  bool has_geodetic = false;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  bool has_vehicle = false;                                  // vehicle pose known (body to NED)
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  bool has_camera = false;                                   // left camera pose known
  Rigid3 world_from_camera;                                  // world = local NED, or first camera
  // 1-sigma of (north, east, depth, roll, pitch, heading); NaN when unknown.
  Eigen::Matrix<double, 6, 1> sigma = Eigen::Matrix<double, 6, 1>::Constant(std::numeric_limits<double>::quiet_NaN());
  bool bridged = false;  // a skipped pair, bridged by the navigation (not from its images)
};

constexpr int kTrajectoryFormatVersion = 2;
void WriteTrajectoryCsv(const std::vector<TrajectoryRow>& rows, const std::string& path);
std::vector<TrajectoryRow> ReadTrajectoryCsv(const std::string& path);
// WGS84 LineString of the vehicle track plus one Point per pair with its
// sigmas; only rows with geodetic positions. `name` goes into the properties.
void WriteTrajectoryGeojson(const std::vector<TrajectoryRow>& rows, const std::string& name, const std::string& path);

}  // namespace seamap
