// The ACFR (stereo_pose_est.data) and KITTI odometry layouts, source detection
// and the image checks shared by every layout.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gdal_priv.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/formats/acfr.h"
#include "seamap/geometry/rotation.h"
#include "sources.h"

namespace seamap::ingest {
namespace {

// vehicle_from_camera of the ACFR layout: a downward rig whose image bottom
// points forward (as oplab_pipeline reads SeaXerocks/ACFR rigs: yaw = Z + 90 deg).
const Eigen::Vector3d kAcfrCameraRpy(0.0, 0.0, -M_PI / 2);

std::vector<fs::path> FilesWithExtension(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

MissionInfo GeoreferencedInfo(const std::string& name, MissionSource source, const fs::path& folder,
                              const GeodeticPoint& origin, const fs::path& origin_file) {
  MissionInfo info;
  info.name = name;
  info.source = source;
  info.input_path = folder.string();
  info.georeferenced = true;
  info.origin = origin;
  try {
    info.utm = UtmZoneOf(origin.latitude_deg, origin.longitude_deg);
  } catch (const Error& e) {
    throw InputError(origin_file.string(), 0, std::string("origin: ") + e.what());
  }
  return info;
}

MissionSource DetectSource(const fs::path& folder) {
  if (!fs::is_directory(folder)) throw InputError(folder.string(), 0, "not a folder (expected a mission, ACFR or KITTI folder)");
  if (fs::exists(folder / "mission.yaml")) return MissionSource::kMission;
  if (fs::exists(folder / "stereo_pose_est.data")) return MissionSource::kAcfr;
  if (fs::is_directory(folder / "image_0") && fs::is_directory(folder / "image_1")) return MissionSource::kKitti;
  throw InputError(folder.string(), 0,
                   "not a survey folder: expected mission.yaml (mission format), stereo_pose_est.data (ACFR layout) "
                   "or image_0/ and image_1/ (KITTI odometry layout)");
}

Survey LoadAcfr(const fs::path& folder, const IngestOptions& options) {
  const fs::path data = folder / "stereo_pose_est.data";
  const AcfrStereoPoseFile file = ReadAcfrStereoPoses(data.string());
  Survey survey;
  survey.info = GeoreferencedInfo(folder.filename().string(), MissionSource::kAcfr, folder, file.origin, data);
  // Calibration: calib/stereo.yaml, stereo.yaml or a single libsnapper .calib.
  fs::path calib;
  for (const fs::path& p : {folder / "calib" / "stereo.yaml", folder / "stereo.yaml"}) {
    if (fs::exists(p)) {
      calib = p;
      break;
    }
  }
  if (!calib.empty()) {
    survey.rig.stereo = ReadStereoRigYaml(calib.string());
  } else {
    const std::vector<fs::path> calibs = FilesWithExtension(folder, ".calib");
    if (calibs.size() != 1) {
      throw InputError(folder.string(), 0,
                       fmt::format("ACFR layout: expected calib/stereo.yaml, stereo.yaml or exactly one .calib file, "
                                   "found {} .calib files",
                                   calibs.size()));
    }
    calib = calibs[0];
    survey.rig.stereo = ReadAcfrCalib(calib.string());
  }
  survey.rig_source = calib;
  survey.rig.vehicle_from_camera = Rigid3(RotationFromRollPitchHeading(kAcfrCameraRpy), Eigen::Vector3d::Zero());
  const fs::path image_dir = fs::is_directory(folder / "images") ? folder / "images" : folder;
  survey.inputs = {data, calib};
  const Rigid3 camera_from_vehicle = survey.rig.vehicle_from_camera.Inverse();
  for (size_t i = 0; i < file.poses.size(); ++i) {
    const AcfrStereoPose& p = file.poses[i];
    const Rigid3 world_from_camera(RotationFromXyzEuler(p.xyz_euler_rad), p.position_ned_m);
    const Rigid3 world_from_vehicle = world_from_camera * camera_from_vehicle;
    PosePrior prior;
    prior.index = static_cast<int>(i);
    prior.time_s = p.time_s;
    prior.position_ned_m = world_from_vehicle.translation;
    prior.rpy_rad = RollPitchHeadingFromRotation(world_from_vehicle.RotationMatrix());
    prior.altitude_m = p.altitude_m;
    const double h2 = std::pow(options.acfr_sigma_h_m, 2), a2 = std::pow(options.acfr_sigma_angle_rad, 2);
    prior.covariance.diagonal() << h2, h2, std::pow(options.acfr_sigma_depth_m, 2), a2, a2, a2;
    survey.priors.push_back(prior);
    survey.pairs.push_back({static_cast<int>(i), p.time_s, (image_dir / p.left).string(), (image_dir / p.right).string(), std::nullopt});
    survey.pair_lines.push_back(p.line);
    if (i > 0) survey.distance_m += (p.position_ned_m - file.poses[i - 1].position_ned_m).head<2>().norm();
  }
  survey.pair_source = data.string();
  survey.navigation = survey.priors;
  survey.nav_diagnostics = {{"navigation", MissionSourceName(survey.info.source)}};
  return survey;
}

Survey LoadKitti(const fs::path& folder, const IngestOptions& options) {
  Survey survey;
  survey.info.name = folder.filename().string();
  survey.info.source = MissionSource::kKitti;
  survey.info.input_path = folder.string();
  survey.info.georeferenced = false;
  // P0 and P1 from calib.txt ("P0: ..." lines) or the unlabelled calib_P0_P1.txt.
  fs::path calib = folder / "calib.txt";
  if (!fs::exists(calib)) calib = folder / "calib_P0_P1.txt";
  if (!fs::exists(calib)) throw InputError(folder.string(), 0, "KITTI layout: expected calib.txt (P0:, P1: lines)");
  std::ifstream in = OpenInput(calib);
  std::vector<std::vector<double>> rows;
  std::string text;
  long line = 0;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ss(text);
    std::string first;
    if (!(ss >> first)) continue;
    std::vector<double> values;
    if (first.back() == ':') {
      if (first != "P0:" && first != "P1:") continue;  // P2, P3, Tr: not used
    } else {
      ss.clear();
      ss.str(text);
    }
    for (double v; ss >> v;) values.push_back(v);
    if (values.size() != 12 || !ss.eof()) {
      throw InputError(calib.string(), line, "expected a 3x4 projection matrix (12 numbers)");
    }
    rows.push_back(values);
  }
  if (rows.size() < 2) throw InputError(calib.string(), 0, "expected the projection matrices P0 and P1");
  auto camera = [](const std::vector<double>& P) {
    PinholeCamera c;
    c.fx = P[0];
    c.cx = P[2];
    c.fy = P[5];
    c.cy = P[6];
    return c;
  };
  survey.rig.stereo.left = camera(rows[0]);
  survey.rig.stereo.right = camera(rows[1]);
  const std::vector<double>& P1 = rows[1];
  survey.rig.stereo.right_from_left = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(P1[3] / P1[0], P1[7] / P1[5], P1[11]));
  if (!(survey.rig.stereo.BaselineM() > 0)) throw InputError(calib.string(), 0, "P1 has no baseline (P1[0][3] = 0)");
  survey.rig_source = calib;

  const std::vector<fs::path> left = FilesWithExtension(folder / "image_0", ".png");
  if (left.empty()) throw InputError((folder / "image_0").string(), 0, "no .png images");
  for (const fs::path& l : left) {
    const fs::path r = folder / "image_1" / l.filename();
    if (!fs::exists(r)) throw InputError(r.string(), 0, "missing right image for " + l.string());
  }
  // Image size from the first image (KITTI calibration does not state it).
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(left[0].c_str(), GA_ReadOnly));
  if (!ds) throw InputError(left[0].string(), 0, "unreadable image");
  survey.rig.stereo.left.width = survey.rig.stereo.right.width = ds->GetRasterXSize();
  survey.rig.stereo.left.height = survey.rig.stereo.right.height = ds->GetRasterYSize();
  GDALClose(ds);

  std::vector<double> times;
  const fs::path times_file = folder / "times.txt";
  if (fs::exists(times_file)) {
    std::ifstream tin = OpenInput(times_file);
    long tl = 0;
    while (std::getline(tin, text)) {
      ++tl;
      if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
      char* end = nullptr;
      const double t = std::strtod(text.c_str(), &end);
      if (end == text.c_str() || !std::isfinite(t)) throw InputError(times_file.string(), tl, "expected a time in seconds");
      if (!times.empty() && t <= times.back()) throw InputError(times_file.string(), tl, "times must be strictly increasing");
      times.push_back(t);
    }
    if (times.size() < left.size()) {
      throw InputError(times_file.string(), tl, fmt::format("{} times for {} images", times.size(), left.size()));
    }
  } else {
    spdlog::warn("{}: no times.txt; assuming 10 Hz", folder.string());
    for (size_t i = 0; i < left.size(); ++i) times.push_back(0.1 * i);
  }
  survey.inputs = {calib, folder / "image_0", folder / "image_1"};
  for (size_t i = 0; i < left.size(); ++i) {
    PosePrior prior;
    prior.index = static_cast<int>(i);
    prior.time_s = times[i];
    prior.has_prior = false;  // camera-only: world = first left camera frame, no navigation
    prior.altitude_m = std::nan("");
    survey.priors.push_back(prior);
    survey.pairs.push_back({static_cast<int>(i), times[i], left[i].string(), (folder / "image_1" / left[i].filename()).string(), std::nullopt});
    survey.pair_lines.push_back(0);
  }
  survey.pair_source = (folder / "image_0").string();
  survey.navigation = survey.priors;
  survey.nav_diagnostics = {{"navigation", MissionSourceName(survey.info.source)}};
  return survey;
}

}  // namespace seamap::ingest
