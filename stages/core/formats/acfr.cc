#include "seamap/formats/acfr.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {

double ParseNumber(const std::string& text, const std::string& path, long line, const std::string& field) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) {
    throw InputError(path, line, fmt::format("field {}: expected a finite number, found '{}'", field, text));
  }
  return v;
}

const char* kFields[] = {"pose id",      "timestamp",       "latitude",        "longitude",        "X (north)",
                         "Y (east)",     "Z (depth)",       "X-axis Euler",    "Y-axis Euler",     "Z-axis Euler",
                         "left image",   "right image",     "altitude",        "bounding radius",  "cross-over flag"};

}  // namespace

AcfrStereoPoseFile ReadAcfrStereoPoses(const std::string& path) {
  std::ifstream in = OpenInput(path);
  AcfrStereoPoseFile file;
  bool have_lat = false, have_lon = false;
  std::string text;
  long line = 0;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ss(text);
    std::vector<std::string> f;
    for (std::string w; ss >> w;) f.push_back(w);
    if (f.empty() || f[0][0] == '%') continue;
    if (f[0] == "ORIGIN_LATITUDE" || f[0] == "ORIGIN_LONGITUDE") {
      if (f.size() != 2) throw InputError(path, line, f[0] + ": expected one value in degrees");
      const double v = ParseNumber(f[1], path, line, f[0]);
      if (f[0] == "ORIGIN_LATITUDE") {
        if (std::abs(v) > 90) throw InputError(path, line, "ORIGIN_LATITUDE outside [-90, 90]");
        file.origin.latitude_deg = v;
        have_lat = true;
      } else {
        file.origin.longitude_deg = v;
        have_lon = true;
      }
      continue;
    }
    if (!have_lat || !have_lon) {
      throw InputError(path, line, "pose line before ORIGIN_LATITUDE and ORIGIN_LONGITUDE");
    }
    if (f.size() != 15) {
      throw InputError(path, line, fmt::format("expected 15 whitespace-separated fields (id, timestamp, latitude, "
                                               "longitude, X, Y, Z, 3 Euler angles, left, right, altitude, radius, "
                                               "cross-over), found {}",
                                               f.size()));
    }
    AcfrStereoPose p;
    p.id = static_cast<long>(ParseNumber(f[0], path, line, kFields[0]));
    p.time_s = ParseNumber(f[1], path, line, kFields[1]);
    p.latitude_deg = ParseNumber(f[2], path, line, kFields[2]);
    p.longitude_deg = ParseNumber(f[3], path, line, kFields[3]);
    for (int k = 0; k < 3; ++k) p.position_ned_m[k] = ParseNumber(f[4 + k], path, line, kFields[4 + k]);
    for (int k = 0; k < 3; ++k) p.xyz_euler_rad[k] = ParseNumber(f[7 + k], path, line, kFields[7 + k]);
    p.left = f[10];
    p.right = f[11];
    p.altitude_m = ParseNumber(f[12], path, line, kFields[12]);
    p.bounding_radius_m = ParseNumber(f[13], path, line, kFields[13]);
    if (f[14] != "0" && f[14] != "1") throw InputError(path, line, "field cross-over flag: expected 0 or 1, found '" + f[14] + "'");
    p.crossover = f[14] == "1";
    p.line = line;
    if (!file.poses.empty() && p.time_s <= file.poses.back().time_s) {
      throw InputError(path, line, fmt::format("timestamp {:.6f} is not after the previous pose's {:.6f}", p.time_s,
                                               file.poses.back().time_s));
    }
    file.poses.push_back(p);
  }
  if (!have_lat || !have_lon) throw InputError(path, 0, "missing ORIGIN_LATITUDE / ORIGIN_LONGITUDE lines");
  if (file.poses.empty()) throw InputError(path, 0, "no pose lines");
  return file;
}

void WriteAcfrStereoPoses(const AcfrStereoPoseFile& file, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "\n% STEREO_POSE_FILE VERSION 2\n%\n% Produced by seamap simulate\n%\n"
       "% Each line: pose id, timestamp [s], latitude [deg], longitude [deg], X north [m], Y east [m], Z depth [m],\n"
       "% X-, Y-, Z-axis Euler angles [rad] (XYZ order, aligning NED with the stereo frame), left image,\n"
       "% right image, vehicle altitude [m], approx. bounding image radius [m], likely cross-over (1/0).\n%\n";
  s << fmt::format("ORIGIN_LATITUDE  {:.16f}\nORIGIN_LONGITUDE {:.16f}\n", file.origin.latitude_deg,
                   file.origin.longitude_deg);
  for (const AcfrStereoPose& p : file.poses) {
    s << fmt::format("{} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{:.16f} \t{} \t{} "
                     "\t{:.16f} \t{:.16f} \t{}\n",
                     p.id, p.time_s, p.latitude_deg, p.longitude_deg, p.position_ned_m.x(), p.position_ned_m.y(),
                     p.position_ned_m.z(), p.xyz_euler_rad.x(), p.xyz_euler_rad.y(), p.xyz_euler_rad.z(), p.left,
                     p.right, p.altitude_m, p.bounding_radius_m, p.crossover ? 1 : 0);
  }
  out.Commit();
}

StereoRig ReadAcfrCalib(const std::string& path) {
  std::ifstream in = OpenInput(path);
  std::vector<double> v;
  std::vector<long> v_line;
  std::string text;
  long line = 0;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ss(text);
    for (std::string w; ss >> w;) {
      v.push_back(ParseNumber(w, path, line, "calibration value"));
      v_line.push_back(line);
    }
  }
  if (v.empty() || v[0] != 2) throw InputError(path, 1, "expected the camera count 2 on the first line");
  constexpr size_t kPerCamera = 27;
  if (v.size() != 1 + 2 * kPerCamera) {
    throw InputError(path, 0, fmt::format("expected 2 cameras of {} values (width height K[9] k1 k2 p1 p2 R[9] T[3]), "
                                          "found {} values",
                                          kPerCamera, v.size() - 1));
  }
  StereoRig rig;
  Eigen::Matrix3d R[2];
  Eigen::Vector3d T[2];
  for (int c = 0; c < 2; ++c) {
    const double* p = &v[1 + c * kPerCamera];
    PinholeCamera& cam = c == 0 ? rig.left : rig.right;
    cam.width = static_cast<int>(p[0]);
    cam.height = static_cast<int>(p[1]);
    cam.fx = p[2];
    cam.cx = p[4];
    cam.fy = p[6];
    cam.cy = p[7];
    if (p[3] != 0.0 || p[5] != 0.0 || p[8] != 0.0 || p[9] != 0.0 || p[10] != 1.0) {
      throw InputError(path, v_line[1 + c * kPerCamera], "camera " + std::to_string(c) +
                                                            ": expected K = [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
    }
    if (!(cam.width > 0 && cam.height > 0 && cam.fx > 0 && cam.fy > 0)) {
      throw InputError(path, v_line[1 + c * kPerCamera], "camera " + std::to_string(c) + ": bad size or focal length");
    }
    cam.distortion = {p[11], p[12], p[13], p[14], 0.0};
    for (int i = 0; i < 9; ++i) R[c](i / 3, i % 3) = p[15 + i];
    T[c] = {p[24], p[25], p[26]};
  }
  if (!R[0].isIdentity(1e-9) || !T[0].isZero(1e-12)) {
    throw InputError(path, v_line[1], "camera 0 must be the reference (identity R, zero T)");
  }
  if ((R[1].transpose() * R[1] - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R[1].determinant() < 0) {
    throw InputError(path, v_line[1 + kPerCamera], "camera 1: R is not a rotation matrix");
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R[1], Eigen::ComputeFullU | Eigen::ComputeFullV);
  rig.right_from_left = Rigid3(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()), T[1]);
  return rig;
}

}  // namespace seamap
