// The mission input format v1 (docs/mission-format.md): mission.yaml and the
// CSV files it names. Readers validate each file on its own (header, numbers,
// time order) and throw InputError naming the file, line and expectation.
#pragma once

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
  double velocity_mps = 0.01;    // DVL velocity white noise, per axis
  double heading_rad = 0.005;    // compass error (bias-like: drives drift per metre)
  double roll_pitch_rad = 0.002; // attitude error
  double depth_m = 0.02;         // pressure depth error
};

struct MissionDescription {
  static constexpr int kFormatVersion = 1;
  std::string name;
  GeodeticPoint origin;
  fs::path calibration;  // absolute (resolved against the mission.yaml folder)
  fs::path index;        // absolute
  Eigen::Vector3d camera_xyz_m = Eigen::Vector3d::Zero();   // left camera in the vehicle frame
  Eigen::Vector3d camera_rpy_rad = Eigen::Vector3d::Zero();
  fs::path nav_solution;           // absolute
  std::optional<fs::path> fixes;   // absolute
  NavSigma sigma;

  Rigid3 VehicleFromCamera() const;
};

// Reads and checks mission.yaml (format_version, required keys, finite values,
// origin latitude/longitude ranges). Paths are resolved but not opened.
MissionDescription ReadMissionYaml(const fs::path& path);
// Writes mission.yaml with paths relative to its folder.
void WriteMissionYaml(const MissionDescription& mission, const fs::path& path);

struct NavRecord {
  double time_s = 0.0;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  double depth_m = 0.0;
  double altitude_m = 0.0;  // NaN when the column is absent or the field empty
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> velocity_body_mps;  // DVL bottom track, when present
};
// Requires time_s, latitude_deg, longitude_deg, depth_m, roll_rad, pitch_rad,
// heading_rad; strictly increasing, finite times; at least two records.
std::vector<NavRecord> ReadNavCsv(const fs::path& path);
void WriteNavCsv(const std::vector<NavRecord>& records, const fs::path& path);

struct FixRecord {
  double time_s = 0.0;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  double depth_m = 0.0;  // NaN when empty
  double sigma_h_m = 0.0;
};
std::vector<FixRecord> ReadFixesCsv(const fs::path& path);
void WriteFixesCsv(const std::vector<FixRecord>& fixes, const fs::path& path);

struct IndexRecord {
  double time_s = 0.0;
  std::string left, right;  // relative to the index file's folder
  long line = 0;            // line in the index file (for messages)
};
// Strictly increasing times, no empty or duplicate names.
std::vector<IndexRecord> ReadImageIndex(const fs::path& path);
void WriteImageIndex(const std::vector<IndexRecord>& records, const fs::path& path);

}  // namespace seamap
