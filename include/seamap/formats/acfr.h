// The ACFR dataset layout: stereo_pose_est.data (STEREO_POSE_FILE VERSION 2, as
// written by seabed_slam) and the libsnapper stereo .calib text file.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/stereo_rig.h"
#include "seamap/geo/geodesy.h"

namespace seamap {

struct AcfrStereoPose {
  long id = 0;
  double time_s = 0.0;
  double latitude_deg = 0.0, longitude_deg = 0.0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();  // of the left camera
  Eigen::Vector3d xyz_euler_rad = Eigen::Vector3d::Zero();   // RotationFromXyzEuler: world_from_camera
  std::string left, right;
  double altitude_m = 0.0;
  double bounding_radius_m = 0.0;
  bool crossover = false;
  long line = 0;  // line in the file (for messages)
};

struct AcfrStereoPoseFile {
  GeodeticPoint origin;
  std::vector<AcfrStereoPose> poses;
};

// Parses the '%' comment header, ORIGIN_LATITUDE/ORIGIN_LONGITUDE and the
// 15-field pose lines. Throws InputError naming the line and field.
AcfrStereoPoseFile ReadAcfrStereoPoses(const std::string& path);
void WriteAcfrStereoPoses(const AcfrStereoPoseFile& file, const std::string& path);

// libsnapper .calib: camera count, then per camera "width height K(9) k1 k2 p1
// p2 R(9) T(3)"; camera 0 is the left one (identity pose), camera 1's R, T take
// left-camera points into the right camera (as OpenCV's R, T).
StereoRig ReadAcfrCalib(const std::string& path);

}  // namespace seamap
