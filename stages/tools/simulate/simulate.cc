#include "seamap/simulate/simulate.h"

#include <atomic>
#include <cmath>
#include <ctime>
#include <functional>

#include <fmt/format.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "noise.h"
#include "render.h"
#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/acfr.h"
#include "seamap/formats/mission.h"
#include "seamap/formats/trajectory.h"
#include "seamap/formats/workspace.h"
#include "seamap/geo/raster.h"
#include "seamap/geometry/rotation.h"
#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"
#include "survey.h"

namespace seamap {
namespace {

constexpr double kStartTimeS = 1714521600.0;  // 2024-05-01T00:00:00Z
const GeodeticPoint kOrigin{-43.0723, 147.9455, 0.0};
constexpr double kDemCellM = 0.02;

StereoRig MakeRig(const sim::SurveyPreset& p) {
  StereoRig rig;
  PinholeCamera c;
  c.width = p.width;
  c.height = p.height;
  c.fx = p.focal_px;
  c.fy = p.focal_px * 1.001;
  c.cx = 0.5 * p.width - 0.5 + 0.004 * p.width;
  c.cy = 0.5 * p.height - 0.5 - 0.003 * p.height;
  c.distortion = {-0.06, 0.012, 0.0004, -0.0003, 0.0};
  rig.left = c;
  c.fx *= 0.998;
  c.fy *= 0.998;
  c.cx -= 0.006 * p.width;
  c.cy += 0.004 * p.height;
  c.distortion = {-0.055, 0.010, -0.0002, 0.0003, 0.0};
  rig.right = c;
  // Right camera 0.10 m along the left camera's x axis, slightly toed in.
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(-0.006, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Vector3d right_centre_in_left(0.10, 0.0008, -0.0005);
  rig.right_from_left = Rigid3(r, -(r * right_centre_in_left));
  return rig;
}

// A ring of n cameras 0.12 m around a point 0.3 m below the vehicle's
// origin, each looking outwards 55 degrees below the horizontal, with the
// left camera's intrinsics; the ring's frame is the vehicle's, shifted.
std::vector<RingCamera> MakeRing(const StereoRig& rig, int n) {
  std::vector<RingCamera> ring;
  const double down = 55.0 * M_PI / 180.0;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const Eigen::Vector3d z(std::cos(a) * std::cos(down), std::sin(a) * std::cos(down), std::sin(down));
    const Eigen::Vector3d x(-std::sin(a), std::cos(a), 0.0);
    Eigen::Matrix3d r;
    r << x, z.cross(x), z;
    RingCamera c;
    c.camera = rig.left;
    c.rig_from_camera = Rigid3(r, Eigen::Vector3d(0.12 * std::cos(a), 0.12 * std::sin(a), 0.0));
    ring.push_back(c);
  }
  return ring;
}

TrajectoryRow MakeRow(double time_s, const std::string& left, const LocalNedFrame& frame, const Eigen::Vector3d& ned,
                      const Eigen::Vector3d& rpy, const Rigid3& vehicle_from_camera) {
  TrajectoryRow row;
  row.time_s = time_s;
  row.left = left;
  const GeodeticPoint g = frame.ToGeodetic({ned.x(), ned.y(), 0.0});
  row.has_geodetic = true;
  row.latitude_deg = g.latitude_deg;
  row.longitude_deg = g.longitude_deg;
  row.has_vehicle = true;
  row.position_ned_m = ned;
  row.rpy_rad = rpy;
  row.has_camera = true;
  row.world_from_camera = Rigid3(RotationFromRollPitchHeading(rpy), ned) * vehicle_from_camera;
  return row;
}

void WriteRawCsv(const fs::path& path, const std::string& header, const std::vector<NavRecord>& records,
                 const std::function<std::string(const NavRecord&)>& fields) {
  AtomicFile out(path);
  out.stream() << header << '\n';
  for (const NavRecord& r : records) out.stream() << FormatFixed(r.time_s, 6) << ',' << fields(r) << '\n';
  out.Commit();
}

// The DVL log: RDI PD0 ensembles at the navigation rate, bottom track in ship
// coordinates (x starboard, y forward, z up) as the seabed's velocity relative
// to the instrument (RDI's sign), ranges along four 30-degree Janus beams.
void WriteDvlPd0(const sim::NavSimulation& nav, const fs::path& path) {
  AtomicFile out(path);
  Pd0Ensemble e;
  e.fixed.firmware_version = 51;
  e.fixed.firmware_revision = 2;
  e.fixed.system_config = 0x4203;  // 600 kHz, 30 degrees, 4-beam Janus, downward
  e.fixed.num_beams = 4;
  e.fixed.num_cells = 0;
  e.fixed.pings_per_ensemble = 1;
  e.fixed.coordinate_transform = 0x10;  // ship coordinates, no tilts
  e.fixed.serial_number = 4242;
  for (size_t k = 0; k < nav.raw.size(); ++k) {
    const NavRecord& r = nav.raw[k];
    const double t = r.time_s;
    const int64_t centis = std::llround(t * 100.0);
    const std::time_t secs = static_cast<std::time_t>(centis / 100);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    const int year = tm.tm_year + 1900, month = tm.tm_mon + 1, day = tm.tm_mday, hour = tm.tm_hour,
              minute = tm.tm_min, second = tm.tm_sec, hundredths = static_cast<int>(centis % 100);
    Pd0VariableLeader& v = e.variable;
    v.ensemble_number = static_cast<uint32_t>(k + 1);
    v.rtc = {year % 100, month, day, hour, minute, second, hundredths};
    v.has_y2k_clock = true;
    v.y2k_rtc = {year / 100, year % 100, month, day, hour, minute, second, hundredths};
    v.speed_of_sound_mps = 1500;
    v.salinity_ppt = 35;
    v.temperature_cdegc = 1050;
    v.transducer_depth_dm = static_cast<int>(std::lround(r.depth_m * 10));
    const Eigen::Vector3d& u = nav.dvl_mps[k];  // forward, starboard, down
    Pd0BottomTrack& bt = e.bottom_track;
    bt.present = true;
    bt.pings_per_ensemble = 1;
    bt.velocity_mmps = {static_cast<int>(std::lround(-u.y() * 1000)), static_cast<int>(std::lround(-u.x() * 1000)),
                        static_cast<int>(std::lround(u.z() * 1000)), 0};
    const auto range_cm = static_cast<uint32_t>(std::lround(r.altitude_m / std::cos(M_PI / 6) * 100));
    bt.range_cm = {range_cm, range_cm, range_cm, range_cm};
    bt.correlation = {250, 250, 250, 250};
    bt.percent_good = {100, 100, 100, 100};
    const std::vector<uint8_t> bytes = EncodePd0Ensemble(e);
    out.stream().write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  out.Commit();
}

// One NMEA line with its checksum and terminator.
std::string NmeaLine(const std::string& body) { return NmeaWithChecksum(body) + "\r\n"; }

// The attitude log: NMEA $PASHR (heading, roll, pitch in degrees) at the
// navigation rate, with a $GPZDA giving the date every 60 s.
void WriteAttitudeNmea(const sim::NavSimulation& nav, const fs::path& path) {
  AtomicFile out(path);
  double next_zda = -1e300;
  for (const NavRecord& r : nav.raw) {
    const double tod = std::fmod(r.time_s, 86400.0);
    const int hour = static_cast<int>(tod / 3600), minute = static_cast<int>(std::fmod(tod, 3600) / 60);
    const double second = std::fmod(tod, 60.0);
    const std::string hms = fmt::format("{:02d}{:02d}{:06.3f}", hour, minute, second);
    if (r.time_s >= next_zda) {
      const std::time_t secs = static_cast<std::time_t>(std::floor(r.time_s));
      std::tm tm{};
      gmtime_r(&secs, &tm);
      out.stream() << NmeaLine(fmt::format("$GPZDA,{},{:02d},{:02d},{:04d},00,00", hms, tm.tm_mday, tm.tm_mon + 1,
                                           tm.tm_year + 1900));
      next_zda = r.time_s + 60.0;
    }
    const double deg = 180.0 / M_PI;
    double heading = std::fmod(r.rpy_rad.z() * deg, 360.0);
    if (heading < 0) heading += 360.0;
    out.stream() << NmeaLine(fmt::format("$PASHR,{},{:06.2f},T,{:+06.2f},{:+06.2f},+0.00,0.057,0.057,0.115,1,1", hms,
                                         heading, r.rpy_rad.x() * deg, r.rpy_rad.y() * deg));
  }
  out.Commit();
}

// The terrain's extent: the path's bounding box plus a margin wider than any
// footprint; `seed` makes the relief.
sim::TerrainSpec TerrainAround(const sim::SurveyPath& path, uint64_t seed) {
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (double s = 0; s <= path.Length(); s += 0.1) {
    Eigen::Vector2d p, d;
    path.At(s, &p, &d);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double margin = 3.0;
  sim::TerrainSpec spec;
  spec.north_min_m = lo.x() - margin;
  spec.north_max_m = hi.x() + margin;
  spec.east_min_m = lo.y() - margin;
  spec.east_max_m = hi.y() + margin;
  spec.seed = seed;
  return spec;
}

// The vehicle's imaging payload: the stereo rig and its mounting (vehicle
// frame), the strobe, and the camera ring (empty without one) with its mounting.
struct Payload {
  StereoRig rig;
  Eigen::Vector3d camera_xyz_m, camera_rpy_rad;
  Rigid3 vehicle_from_camera;
  Eigen::Vector3d strobe_in_vehicle;
  std::vector<RingCamera> ring;
  Rigid3 vehicle_from_ring;
};

Payload MakePayload(const sim::SurveyPreset& preset, int ring_cameras) {
  Payload payload;
  payload.rig = MakeRig(preset);
  payload.camera_xyz_m = Eigen::Vector3d(0.5, 0.0, 0.2);
  payload.camera_rpy_rad = Eigen::Vector3d(0.0, 0.0, -M_PI / 2);
  payload.vehicle_from_camera = Rigid3(RotationFromRollPitchHeading(payload.camera_rpy_rad), payload.camera_xyz_m);
  payload.strobe_in_vehicle = Eigen::Vector3d(0.5, 0.0, 0.25);
  payload.ring = MakeRing(payload.rig, ring_cameras);
  payload.vehicle_from_ring = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 0.0, 0.3));
  return payload;
}

// Image times: from the start of line 0 to the end, off the navigation clock.
std::vector<double> ImageTimes(const sim::SurveyPreset& preset, double lead_in_m, const sim::TrueTrajectory& truth) {
  std::vector<double> image_times;
  for (double t = kStartTimeS + lead_in_m / preset.speed_mps + 0.037; t < truth.EndTime() - 0.5;
       t += preset.image_period_s) {
    image_times.push_back(t);
  }
  return image_times;
}

// Per image (in time order): the pair's and the ring's file names and the
// true left camera pose, as a ground truth trajectory row and as a transform.
struct ImagePlan {
  std::vector<IndexRecord> index;
  std::vector<RingIndexRecord> ring_index;  // empty without a ring
  std::vector<TrajectoryRow> gt_rows;
  std::vector<Rigid3> world_from_left;
};

ImagePlan PlanImages(const std::vector<double>& image_times, const sim::TrueTrajectory& truth,
                     const LocalNedFrame& frame, const Payload& payload) {
  const std::vector<RingCamera>& ring = payload.ring;
  ImagePlan plan;
  plan.index.resize(image_times.size());
  plan.ring_index.resize(ring.empty() ? 0 : image_times.size());
  plan.gt_rows.resize(image_times.size());
  plan.world_from_left.resize(image_times.size());
  for (size_t i = 0; i < image_times.size(); ++i) {
    const double t = image_times[i];
    plan.index[i] = {t, fmt::format("pair{:05d}_left.png", i), fmt::format("pair{:05d}_right.png", i)};
    const sim::TruePose pose = truth.At(t);
    plan.gt_rows[i] = MakeRow(t, plan.index[i].left, frame, pose.position_ned_m, pose.rpy_rad,
                              payload.vehicle_from_camera);
    plan.world_from_left[i] = plan.gt_rows[i].world_from_camera;
    if (ring.empty()) continue;
    plan.ring_index[i].time_s = t;
    for (size_t c = 0; c < ring.size(); ++c) {
      plan.ring_index[i].images.push_back(fmt::format("ring/pair{:05d}_cam{}.png", i, c));
    }
  }
  return plan;
}

// Renders every pair (and its ring images) at its true pose, lit by the
// strobe, with sensor noise seeded from `seed` and the pair's number, in
// parallel, into the mission's image folder; throws IoError naming a pair
// that could not be written.
void RenderImages(const std::vector<double>& image_times, const ImagePlan& images, const sim::TrueTrajectory& truth,
                  const sim::Terrain& terrain, const Payload& payload, uint64_t seed, const MissionFiles& mission) {
  const StereoRig& rig = payload.rig;
  const std::vector<RingCamera>& ring = payload.ring;
  const sim::RenderSettings settings;
  const sim::Renderer left_renderer(terrain, rig.left, settings), right_renderer(terrain, rig.right, settings);
  std::vector<sim::Renderer> ring_renderers;
  ring_renderers.reserve(ring.size());
  for (const RingCamera& c : ring) ring_renderers.emplace_back(terrain, c.camera, settings);
  Progress progress("render pairs", static_cast<int64_t>(image_times.size()));
  std::atomic<int> failed_pair{-1};
  cv::parallel_for_(cv::Range(0, static_cast<int>(image_times.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end && failed_pair < 0; ++i) {
      const sim::TruePose pose = truth.At(image_times[i]);
      const Eigen::Vector3d light =
          Rigid3(RotationFromRollPitchHeading(pose.rpy_rad), pose.position_ned_m) * payload.strobe_in_vehicle;
      const Rigid3 world_from_right = images.world_from_left[i] * rig.right_from_left.Inverse();
      const uint64_t noise = sim::SplitMix64(seed * 1000003ull + i);
      const cv::Mat left = left_renderer.Render(images.world_from_left[i], light, noise);
      const cv::Mat right = right_renderer.Render(world_from_right, light, noise ^ 0xabcdefull);
      if (!cv::imwrite((mission.ImagesDir() / images.index[i].left).string(), left) ||
          !cv::imwrite((mission.ImagesDir() / images.index[i].right).string(), right)) {
        failed_pair = i;  // exceptions must not cross the OpenCV thread pool
      }
      const Rigid3 world_from_vehicle(RotationFromRollPitchHeading(pose.rpy_rad), pose.position_ned_m);
      for (size_t c = 0; c < ring.size(); ++c) {
        const Rigid3 world_from_ring_camera = world_from_vehicle * payload.vehicle_from_ring * ring[c].rig_from_camera;
        const cv::Mat image =
            ring_renderers[c].Render(world_from_ring_camera, light, noise ^ (0x5bd1e995ull * (c + 1)));
        if (!cv::imwrite((mission.ImagesDir() / images.ring_index[i].images[c]).string(), image)) failed_pair = i;
      }
      progress.Tick();
    }
  }, static_cast<double>(image_times.size()));
  if (failed_pair >= 0) {
    throw IoError(mission.ImagesDir().string(), "cannot write image pair " + std::to_string(failed_pair.load()));
  }
}

// The navigation logs: the vehicle's own dead-reckoned solution (nav.csv) and
// the USBL fixes, geodetic, and the raw DVL, attitude and depth logs; returns
// the number of fixes.
size_t WriteNavigationLogs(const sim::NavSimulation& nav, const LocalNedFrame& frame, const MissionFiles& mission) {
  std::vector<NavRecord> nav_csv;
  for (size_t k = 0; k < nav.dr.size(); ++k) {
    const NavSample& s = nav.dr[k];
    NavRecord r;
    r.time_s = s.time_s;
    const GeodeticPoint g = frame.ToGeodetic(Eigen::Vector3d(s.position_ned_m.x(), s.position_ned_m.y(), 0.0));
    r.latitude_deg = g.latitude_deg;
    r.longitude_deg = g.longitude_deg;
    r.depth_m = s.position_ned_m.z();
    r.altitude_m = s.altitude_m;
    r.rpy_rad = s.rpy_rad;
    r.velocity_body_mps = nav.raw[k].velocity_body_mps;
    nav_csv.push_back(r);
  }
  std::vector<FixRecord> fixes;
  for (size_t k = 0; k < nav.usbl_ned.size(); ++k) {
    const GeodeticPoint g = frame.ToGeodetic(Eigen::Vector3d(nav.usbl_ned[k].x(), nav.usbl_ned[k].y(), 0.0));
    fixes.push_back({nav.usbl_time_s[k], g.latitude_deg, g.longitude_deg, nav.usbl_ned[k].z(), nav.usbl_sigma_m});
  }
  WriteNavCsv(nav_csv, mission.Nav());
  WriteFixesCsv(fixes, mission.Fixes());
  WriteDvlPd0(nav, mission.RawDir() / "dvl.pd0");
  WriteAttitudeNmea(nav, mission.RawDir() / "attitude.nmea");
  WriteRawCsv(mission.RawDir() / "depth.csv", "time_s,depth_m", nav.raw,
              [](const NavRecord& r) { return FormatFixed(r.depth_m, 4); });
  return fixes.size();
}

// The image index and the calibration, the ring's too when there is one.
void WriteImageIndexAndCalibration(const ImagePlan& images, const Payload& payload, const MissionFiles& mission) {
  WriteImageIndex(images.index, mission.ImageIndex());
  WriteStereoRigYaml(payload.rig, mission.Calibration().string());
  if (!payload.ring.empty()) {
    WriteRingIndex(images.ring_index, mission.ImagesDir() / "ring.csv");
    WriteCameraRingYaml(payload.ring, (mission.Calibration().parent_path() / "ring.yaml").string());
  }
}

// The raw logs, fused by ingest (navigation: auto); nav.csv is the vehicle's own DR.
std::vector<NavSensor> RawNavSensors(const sim::NavSimulation& nav, const MissionFiles& mission) {
  NavSensor dvl;
  dvl.type = NavSensorType::kDvl;
  dvl.format = "pd0";
  dvl.path = mission.RawDir() / "dvl.pd0";
  dvl.xyz_m = nav.dvl_lever_m;
  NavSensor attitude;
  attitude.type = NavSensorType::kAttitude;
  attitude.format = "nmea";
  attitude.path = mission.RawDir() / "attitude.nmea";
  NavSensor depth;
  depth.type = NavSensorType::kDepth;
  depth.format = "csv";
  depth.path = mission.RawDir() / "depth.csv";
  return {dvl, attitude, depth};
}

// mission.yaml: the survey named after its preset and seed, its files, the
// payload's mounting, the sensors' noise and the surface fix the DR starts from.
void WriteMissionDescription(const std::string& name, const sim::NavSimulation& nav, const LocalNedFrame& frame,
                             const Payload& payload, const MissionFiles& mission) {
  MissionDescription description;
  description.name = name;
  description.origin = kOrigin;
  description.calibration = mission.Calibration();
  description.index = mission.ImageIndex();
  description.camera_xyz_m = payload.camera_xyz_m;
  description.camera_rpy_rad = payload.camera_rpy_rad;
  description.nav_solution = mission.Nav();
  description.fixes = mission.Fixes();
  description.sigma = nav.sigma;
  if (!payload.ring.empty()) {
    description.ring = CameraRingDescription{mission.Calibration().parent_path() / "ring.yaml",
                                             mission.ImagesDir() / "ring.csv", payload.vehicle_from_ring};
  }
  description.sensors = RawNavSensors(nav, mission);
  const GeodeticPoint start = frame.ToGeodetic({nav.start_fix_ned.x(), nav.start_fix_ned.y(), 0.0});
  description.initial_position = GeodeticPoint{start.latitude_deg, start.longitude_deg, 0.0};
  WriteMissionYaml(description, mission.Description());
}

// The same survey in the ACFR layout (dead-reckoned camera poses) at `path`.
void WriteAcfrPoses(const std::vector<double>& image_times, const std::vector<IndexRecord>& index,
                    const sim::NavSimulation& nav, const LocalNedFrame& frame, const Rigid3& vehicle_from_camera,
                    const sim::SurveyPreset& preset, const fs::path& path) {
  AcfrStereoPoseFile acfr;
  acfr.origin = kOrigin;
  for (size_t i = 0; i < image_times.size(); ++i) {
    const NavSample s = InterpolateNav(nav.dr, image_times[i]);
    const Rigid3 cam = s.WorldFromVehicle() * vehicle_from_camera;
    AcfrStereoPose p;
    p.id = static_cast<long>(i);
    p.time_s = image_times[i];
    const GeodeticPoint g = frame.ToGeodetic({cam.translation.x(), cam.translation.y(), 0.0});
    p.latitude_deg = g.latitude_deg;
    p.longitude_deg = g.longitude_deg;
    p.position_ned_m = cam.translation;
    p.xyz_euler_rad = XyzEulerFromRotation(cam.RotationMatrix());
    p.left = index[i].left;
    p.right = index[i].right;
    p.altitude_m = s.altitude_m;
    p.bounding_radius_m = 0.5 * std::hypot(preset.width, preset.height) / preset.focal_px * s.altitude_m;
    acfr.poses.push_back(p);
  }
  WriteAcfrStereoPoses(acfr, path.string());
}

// The true DEM (elevation, up) on a kDemCellM grid in `zone`, over the
// terrain's extent, as a GeoTIFF at `path`.
void WriteTrueDem(const sim::TerrainSpec& spec, const sim::Terrain& terrain, const LocalNedFrame& frame,
                  const UtmZone& zone, const fs::path& path) {
  Eigen::Vector2d utm_lo(1e18, 1e18), utm_hi(-1e18, -1e18);
  for (double n : {spec.north_min_m, spec.north_max_m}) {
    for (double e : {spec.east_min_m, spec.east_max_m}) {
      const GeodeticPoint g = frame.ToGeodetic(Eigen::Vector3d(n, e, 0));
      const Eigen::Vector2d u = GeodeticToUtm(g.latitude_deg, g.longitude_deg, zone);
      utm_lo = utm_lo.cwiseMin(u);
      utm_hi = utm_hi.cwiseMax(u);
    }
  }
  GeoRaster dem;
  dem.cell_size_m = kDemCellM;
  dem.x0 = std::floor(utm_lo.x() / kDemCellM) * kDemCellM;
  dem.y0 = std::ceil(utm_hi.y() / kDemCellM) * kDemCellM;
  dem.epsg = zone.Epsg();
  const int cols = static_cast<int>(std::ceil((utm_hi.x() - dem.x0) / kDemCellM));
  const int rows = static_cast<int>(std::ceil((dem.y0 - utm_lo.y()) / kDemCellM));
  dem.bands = {cv::Mat(rows, cols, CV_32F)};
  dem.band_names = {"elevation_m"};
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      for (int c = 0; c < cols; ++c) {
        const Eigen::Vector2d ll = UtmToGeodetic(Eigen::Vector2d(dem.CellX(c), dem.CellY(r)), zone);
        const Eigen::Vector3d ned = frame.ToNed({ll.x(), ll.y(), 0.0});
        dem.bands[0].at<float>(r, c) = static_cast<float>(-terrain.Depth(ned.x(), ned.y()));
      }
    }
  });
  WriteGeoTiff(dem, path.string());
}

// gt/simulation.yaml at `path`: the preset and seed, the summary's figures,
// the USBL's quality and outliers, the seafloor's depths, the DEM's CRS.
void WriteSimulationInfo(const SimulateOptions& options, const sim::SurveyPreset& preset,
                         const SimulateSummary& summary, const sim::NavSimulation& nav, const sim::Terrain& terrain,
                         const UtmZone& zone, const fs::path& path) {
  YAML::Emitter info;
  info << YAML::BeginMap << YAML::Key << "preset" << YAML::Value << preset.name << YAML::Key << "seed" << YAML::Value
       << options.seed << YAML::Key << "lines" << YAML::Value << preset.lines << YAML::Key << "line_length_m"
       << YAML::Value << preset.line_length_m << YAML::Key << "pairs" << YAML::Value << summary.num_pairs << YAML::Key
       << "path_length_m"
       << YAML::Value << summary.path_length_m << YAML::Key << "dr_final_drift_m" << YAML::Value << summary.final_drift_m
       << YAML::Key << "dr_max_drift_m" << YAML::Value << summary.max_drift_m << YAML::Key << "dr_drift_fraction"
       << YAML::Value << summary.drift_fraction << YAML::Key << "usbl_fixes" << YAML::Value << summary.num_fixes
       << YAML::Key << "usbl_sigma_h_m" << YAML::Value << nav.usbl_sigma_m << YAML::Key << "seafloor_relief_m"
       << YAML::Value << summary.relief_m << YAML::Key << "seafloor_depth_range_m" << YAML::Value << YAML::Flow
       << std::vector<double>{terrain.MinDepth(), terrain.MaxDepth()} << YAML::Key << "dem_epsg" << YAML::Value
       << zone.Epsg();
  std::vector<double> outlier_times;
  for (size_t k = 0; k < nav.usbl_time_s.size(); ++k) {
    if (nav.usbl_outlier[k]) outlier_times.push_back(nav.usbl_time_s[k]);
  }
  info << YAML::Key << "ring_cameras" << YAML::Value << options.ring_cameras;
  info << YAML::Key << "usbl_outlier_times_s" << YAML::Value << YAML::Flow << outlier_times << YAML::EndMap;
  WriteFileAtomic(path, std::string(info.c_str()) + "\n");
}

}  // namespace

const OptionTable& SimulateOptions::Table() {
  static const OptionTable table = OptionTable("simulate", "the seafloor survey simulator", {
      {"preset", &SimulateOptions::preset, "", Choices{"tiny", "small", "medium", "large"}, "small",
       "survey size: about 30 (tiny), 200 (small), 1000 (medium) or 5000 (large) stereo pairs"},
      {"lines", &SimulateOptions::lines, "", Range::AtLeast(2).OrZero("the preset's"), 0,
       "lawnmower strips (north-south, 1.5 m apart): with line_length_m, any survey size (about 2 pairs per metre "
       "of track)"},
      {"line_length_m", &SimulateOptions::line_length_m, "m", Range::Closed(2, 10000).OrZero("the preset's"), 0.0,
       "length of each strip"},
      {"threads", &SimulateOptions::threads, "", Range::AtLeast(0), 0, "render threads (0: all cores)"},
      {"usbl_sigma_h_m", Member(&SimulateOptions::usbl, &sim::UsblSpec::sigma_h_m), "m", Range::Above(0), 1.5,
       "USBL fix 1-sigma per horizontal axis"},
      {"usbl_period_s", Member(&SimulateOptions::usbl, &sim::UsblSpec::period_s), "s", Range::Above(0), 15.0,
       "mean interval between USBL fixes (each uniform in [2/3, 4/3] of it)"},
      {"usbl_outlier_rate", Member(&SimulateOptions::usbl, &sim::UsblSpec::outlier_rate), "", Range::Closed(0, 0.5), 1.0 / 12.0,
       "fraction of USBL fixes with a gross 8-20 m error"},
      {"ring_cameras", &SimulateOptions::ring_cameras, "", Range::Closed(3, 12).OrZero("none"), 0,
       "also a ring of this many monocular cameras looking outwards and down (Ladybug-style), synchronised with "
       "the stereo pair"},
  });
  return table;
}

SimulateOptions::SimulateOptions() { Table().SetDefaults(this); }
// The output folder is the command line's, not the table's.
bool SimulateOptions::Check(std::string* why) const {
  if (out.empty()) return *why = "--out: an output folder is required", false;
  return Table().Check(*this, why);
}

SimulateSummary RunSimulate(const SimulateOptions& options) {
  Timer timer = StartStage("simulate", options);
  const fs::path out = NormalizedPath(options.out);
  if (fs::exists(out) && !fs::is_empty(out) && !fs::exists(GroundTruthFiles{out / "gt"}.Info())) {
    throw IoError(out.string(), "exists and is not a simulated survey (no gt/simulation.yaml): refusing to replace it");
  }

  sim::SurveyPreset preset = sim::GetPreset(options.preset);
  if (options.lines > 0) preset.lines = options.lines;
  if (options.line_length_m > 0) preset.line_length_m = options.line_length_m;
  if (options.threads > 0) cv::setNumThreads(options.threads);

  // Terrain, true trajectory, navigation sensors (the true trajectory keeps
  // references to the path and the terrain).
  double lead_in_m = 0;
  const sim::SurveyPath path(sim::LawnmowerWaypoints(preset, &lead_in_m), 0.5 * preset.line_spacing_m);
  const sim::TerrainSpec spec = TerrainAround(path, options.seed);
  const sim::Terrain terrain(spec);
  spdlog::info("terrain {:.1f} x {:.1f} m, depth {:.2f}..{:.2f} m (relief {:.2f} m), max slope {:.2f}",
               spec.north_max_m - spec.north_min_m, spec.east_max_m - spec.east_min_m, terrain.MinDepth(),
               terrain.MaxDepth(), terrain.MaxDepth() - terrain.MinDepth(), terrain.MaxSlope());
  const sim::TrueTrajectory truth(path, terrain, preset, kStartTimeS);
  const sim::NavSimulation nav = sim::SimulateNavigation(truth, terrain, options.seed, options.usbl);
  const Payload payload = MakePayload(preset, options.ring_cameras);
  const LocalNedFrame frame(kOrigin);
  const std::vector<double> image_times = ImageTimes(preset, lead_in_m, truth);

  StagingDir staging(out);
  const MissionFiles mission{staging.path()};
  const GroundTruthFiles gt{staging.path() / "gt"};
  for (const fs::path& d : {mission.ImagesDir(), mission.Calibration().parent_path(), mission.RawDir(), gt.dir}) {
    fs::create_directories(d);
  }

  const ImagePlan images = PlanImages(image_times, truth, frame, payload);
  if (!payload.ring.empty()) fs::create_directories(mission.ImagesDir() / "ring");
  if (options.render_images) RenderImages(image_times, images, truth, terrain, payload, options.seed, mission);

  const size_t num_fixes = WriteNavigationLogs(nav, frame, mission);
  WriteImageIndexAndCalibration(images, payload, mission);
  WriteMissionDescription(fmt::format("seamap-sim-{}-seed{}", preset.name, options.seed), nav, frame, payload,
                          mission);
  WriteAcfrPoses(image_times, images.index, nav, frame, payload.vehicle_from_camera, preset,
                 staging.path() / "stereo_pose_est.data");

  // Ground truth: exact poses and the true DEM in the origin's UTM zone.
  WriteTrajectoryCsv(images.gt_rows, gt.Trajectory().string());
  const UtmZone zone = UtmZoneOf(kOrigin.latitude_deg, kOrigin.longitude_deg);
  WriteTrueDem(spec, terrain, frame, zone, gt.Dem());

  SimulateSummary summary;
  summary.num_pairs = static_cast<int>(image_times.size());
  summary.path_length_m = path.Length();
  summary.final_drift_m = nav.final_drift_m;
  summary.max_drift_m = nav.max_drift_m;
  summary.drift_fraction = nav.final_drift_m / path.Length();
  summary.num_fixes = static_cast<int>(num_fixes);
  summary.relief_m = terrain.MaxDepth() - terrain.MinDepth();
  WriteSimulationInfo(options, preset, summary, nav, terrain, zone, gt.Info());
  staging.Commit();

  summary.wall_time_s = timer.ElapsedSeconds();
  spdlog::info("{} pairs over {:.1f} m, DR drift {:.2f} m ({:.2f} % of distance), {} USBL fixes, {:.1f} s",
               summary.num_pairs, summary.path_length_m, summary.final_drift_m, 100 * summary.drift_fraction,
               summary.num_fixes, summary.wall_time_s);
  return summary;
}

}  // namespace seamap
