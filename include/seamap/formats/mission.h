// The mission input format v1 (docs/mission-format.md): mission.yaml and the
// CSV files it names. Readers validate each file on its own (header, numbers,
// time order) and throw InputError naming the file, line and expectation.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/core/fs.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

// 1-sigma noise of the navigation sensors (mission.yaml navigation.sigma).
struct NavSigma {
  double velocity_mps = 0.01;  // DVL velocity white noise, per axis
  // Compass error model: heading error = b0 + bc cos(h) + bs sin(h) (a bias and
  // the one-cycle deviation); the 1-sigma of each coefficient (drives the
  // dead-reckoning drift per metre travelled).
  double heading_rad = 0.005;
  double heading_noise_rad = 0.002;  // white compass noise per sample
  double roll_pitch_rad = 0.002;     // attitude error
  double depth_m = 0.02;             // pressure depth error
  double dvl_scale = 0.005;          // 1-sigma of the DVL's velocity scale-factor error (dimensionless)
};

// A raw navigation sensor log named in mission.yaml (navigation.sensors).
enum class NavSensorType { kDvl, kAttitude, kDepth, kFix };
const char* NavSensorTypeName(NavSensorType type);  // "dvl", "attitude", "depth", "fix"

struct NavSensor {
  NavSensorType type = NavSensorType::kDvl;
  std::string format;  // dvl: pd0|csv; attitude: nmea|csv|pd0; depth: csv|pd0; fix: nmea|csv
  fs::path path;       // absolute
  // Mounting in the vehicle frame: lever arm (sensor origin) and rotation
  // (vehicle_from_sensor, ZYX roll-pitch-yaw as the attitude convention).
  Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  double time_offset_s = 0.0;  // added to the log's times to get vehicle (UNIX) time
  // 1-sigma horizontal error of the fixes (m); required for NMEA fixes,
  // overrides the CSV's sigma_h_m column when given. NaN = not given.
  double sigma_h_m = NAN;
  long line = 0;  // of the entry in mission.yaml (for messages)
};

// A camera on a pan/tilt unit: vehicle_from_camera(t) = vehicle_T_pan *
// Rz(pan(t)) * pan_T_tilt * Ry(tilt(t)) * tilt_T_camera, the joint angles read
// from a CSV log (time_s, pan_rad, tilt_rad) and interpolated at image times.
struct PanTiltMount {
  fs::path log;  // absolute
  Rigid3 vehicle_T_pan, pan_T_tilt, tilt_T_camera;
  double time_offset_s = 0.0;  // added to the log's times

  Rigid3 VehicleFromCamera(double pan_rad, double tilt_rad) const;
};

// An N-camera ring synchronised with the stereo pair (camera_ring): its
// calibration (calib/ring.yaml: intrinsics and each camera in the ring's
// frame), its image index (time_s, cam0 .. cam{N-1}) and the ring's mount.
struct CameraRingDescription {
  fs::path calibration;  // absolute
  fs::path index;        // absolute
  Rigid3 vehicle_T_ring;
};

struct MissionDescription {
  static constexpr int kFormatVersion = 1;
  std::string name;
  GeodeticPoint origin;
  fs::path calibration;                                    // absolute (resolved against the mission.yaml folder)
  fs::path index;                                          // absolute
  Eigen::Vector3d camera_xyz_m = Eigen::Vector3d::Zero();  // left camera in the vehicle frame
  Eigen::Vector3d camera_rpy_rad = Eigen::Vector3d::Zero();
  std::optional<PanTiltMount> pan_tilt;  // replaces vehicle_T_camera when the camera moves
  std::optional<CameraRingDescription> ring;
  fs::path nav_solution;           // absolute; empty when the mission gives raw sensors only
  std::optional<fs::path> fixes;   // absolute
  std::vector<NavSensor> sensors;  // raw logs; when present they are fused instead of nav_solution
  // Start position for raw-sensor dead reckoning without fixes.
  std::optional<GeodeticPoint> initial_position;
  NavSigma sigma;

  Rigid3 VehicleFromCamera() const;
};

// Reads and checks mission.yaml (format_version, required keys, finite values,
// origin latitude/longitude ranges). Paths are resolved but not opened.
MissionDescription ReadMissionYaml(const fs::path& path);
// Writes mission.yaml with paths relative to its folder.
void WriteMissionYaml(const MissionDescription& mission, const fs::path& path);

// A record a reader left out: where ("FILE:LINE") and why.
struct SkippedRecord {
  std::string where, why;
};

struct NavRecord {
  double time_s = 0.0;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  double depth_m = 0.0;
  double altitude_m = 0.0;  // NaN when the column is absent or the field empty
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> velocity_body_mps;  // DVL bottom track, when present
  long line = 0;                                     // in the file read (0: not read from one)
};
// Requires the columns time_s, latitude_deg, longitude_deg, depth_m,
// roll_rad, pitch_rad, heading_rad. A record is bad when a field is not a
// number, out of its range (nav/limits.h; radians for the angles) or its time
// is not after the previous record's: an InputError, or with `skipped` the
// record is left out and listed there. At least two good records.
std::vector<NavRecord> ReadNavCsv(const fs::path& path, std::vector<SkippedRecord>* skipped = nullptr);
void WriteNavCsv(const std::vector<NavRecord>& records, const fs::path& path);

struct FixRecord {
  double time_s = 0.0;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  double depth_m = 0.0;  // NaN when empty
  double sigma_h_m = 0.0;
  long line = 0;  // in the file read (0: not read from one)
};
// Columns time_s, latitude_deg, longitude_deg, sigma_h_m (depth_m optional);
// bad records as in ReadNavCsv.
std::vector<FixRecord> ReadFixesCsv(const fs::path& path, std::vector<SkippedRecord>* skipped = nullptr);
void WriteFixesCsv(const std::vector<FixRecord>& fixes, const fs::path& path);

struct IndexRecord {
  double time_s = 0.0;
  std::string left, right;  // relative to the index file's folder
  long line = 0;            // line in the index file (for messages)
};
// Strictly increasing times, no empty or duplicate names.
std::vector<IndexRecord> ReadImageIndex(const fs::path& path);
void WriteImageIndex(const std::vector<IndexRecord>& records, const fs::path& path);

// The camera ring's index (camera_ring.index): time_s, cam0 .. cam{N-1}.
struct RingIndexRecord {
  double time_s = 0.0;
  std::vector<std::string> images;  // one per camera, relative to the index file's folder
  long line = 0;
};
// Columns cam0 .. cam{cameras-1} required; strictly increasing times, no
// empty or duplicate names.
std::vector<RingIndexRecord> ReadRingIndex(const fs::path& path, int cameras);
void WriteRingIndex(const std::vector<RingIndexRecord>& records, const fs::path& path);

}  // namespace seamap
