#include "seamap/ingest/ingest.h"

#include <cmath>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/trajectory.h"
#include "sources.h"

namespace seamap {

bool IngestOptions::Check(std::string* why) const {
  if (mission.empty()) return *why = "MISSION: a mission, ACFR or KITTI folder is required", false;
  if (navigation != "auto" && navigation != "sensors" && navigation != "solution") {
    return *why = "navigation: expected auto, sensors or solution, not '" + navigation + "'", false;
  }
  if (!(fix_gate_chi2 > 0)) return *why = "fix_gate_chi2: expected > 0 (chi-square, 2 dof)", false;
  if (!(max_gap_s > 0)) return *why = "max_gap_s: expected > 0 seconds", false;
  if (!(initial_sigma_h_m > 0)) return *why = "initial_sigma_h_m: expected > 0 metres", false;
  if (!(acfr_sigma_h_m > 0 && acfr_sigma_depth_m > 0 && acfr_sigma_angle_rad > 0)) {
    return *why = "acfr_sigma_*: expected positive standard deviations", false;
  }
  return true;
}

void IngestOptions::Bind(OptionTable* t) {
  t->Add("use_fixes", &use_fixes, "use USBL/GPS fixes to correct dead reckoning (bool)");
  t->Add("check_images", &check_images, "open every image to check it exists, reads and has the calibrated size (bool)");
  t->Add("navigation", &navigation,
         "mission folder navigation: auto (raw sensors when listed, else the logged solution), sensors or solution");
  t->Add("fix_gate_chi2", &fix_gate_chi2,
         "reject fixes whose squared Mahalanobis innovation exceeds this (chi-square 2 dof, > 0; 11.83 = 3 sigma)");
  t->Add("max_gap_s", &max_gap_s, "raw sensors: report gaps between samples longer than this (s, > 0)");
  t->Add("initial_sigma_h_m", &initial_sigma_h_m,
         "1-sigma horizontal error of a logged solution's start or of navigation.initial_position (m, > 0)");
  t->Add("acfr_sigma_h_m", &acfr_sigma_h_m, "ACFR layout: 1-sigma of the imported positions (m, > 0)");
  t->Add("acfr_sigma_depth_m", &acfr_sigma_depth_m, "ACFR layout: 1-sigma of the imported depths (m, > 0)");
  t->Add("acfr_sigma_angle_rad", &acfr_sigma_angle_rad, "ACFR layout: 1-sigma of the imported angles (rad, > 0)");
}

namespace {

std::vector<TrajectoryRow> TrajectoryFromPriors(const ingest::Survey& survey) {
  std::vector<TrajectoryRow> rows;
  std::unique_ptr<LocalNedFrame> frame;
  if (survey.info.georeferenced) frame = std::make_unique<LocalNedFrame>(survey.info.origin);
  for (size_t i = 0; i < survey.pairs.size(); ++i) {
    const PosePrior& p = survey.priors[i];
    TrajectoryRow row;
    row.time_s = p.time_s;
    row.left = fs::path(survey.pairs[i].left).filename().string();
    if (p.has_prior) {
      row.has_vehicle = true;
      row.position_ned_m = p.position_ned_m;
      row.rpy_rad = p.rpy_rad;
      row.has_camera = true;
      row.world_from_camera = p.WorldFromVehicle() * survey.pairs[i].VehicleFromCamera(survey.rig.vehicle_from_camera);
      row.sigma = p.covariance.diagonal().cwiseSqrt();
      if (frame) {
        const GeodeticPoint g = frame->ToGeodetic({p.position_ned_m.x(), p.position_ned_m.y(), 0.0});
        row.has_geodetic = true;
        row.latitude_deg = g.latitude_deg;
        row.longitude_deg = g.longitude_deg;
      }
    } else if (i == 0) {
      // Camera-only survey: the world frame is the first left camera.
      row.has_camera = true;
      row.world_from_camera = Rigid3::Identity();
      row.sigma.setZero();
    }
    rows.push_back(row);
  }
  return rows;
}

ingest::Survey LoadAndValidate(const IngestOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
  const fs::path folder = NormalizedPath(options.mission);
  const MissionSource source = ingest::DetectSource(folder);
  spdlog::info("{}: {} layout", folder.string(), MissionSourceName(source));
  ingest::Survey survey = source == MissionSource::kMission ? ingest::LoadMission(folder, options)
                          : source == MissionSource::kAcfr  ? ingest::LoadAcfr(folder, options)
                                                            : ingest::LoadKitti(folder, options);
  if (options.check_images) {
    ingest::CheckImages(survey);
  } else {
    spdlog::warn("image checks skipped (check_images: false)");
  }
  return survey;
}

}  // namespace

int CheckIngestInput(const IngestOptions& options) {
  return static_cast<int>(LoadAndValidate(options).pairs.size());
}

IngestSummary RunIngest(const IngestOptions& options, const Workspace& workspace) {
  LogStageHeading("ingest");
  Timer timer;
  ingest::Survey survey = LoadAndValidate(options);
  const fs::path folder = NormalizedPath(options.mission);
  const MissionSource source = survey.info.source;

  IngestSummary summary;
  summary.source = source;
  summary.num_pairs = static_cast<int>(survey.pairs.size());
  summary.num_fixes_used = survey.num_fixes_used;
  summary.distance_m = survey.distance_m;
  for (const PosePrior& p : survey.priors) {
    if (!p.has_prior) continue;
    const double s = std::sqrt(p.covariance(0, 0));
    summary.mean_sigma_h_m += s / survey.priors.size();
    summary.max_sigma_h_m = std::max(summary.max_sigma_h_m, s);
  }
  const std::vector<TrajectoryRow> trajectory = TrajectoryFromPriors(survey);

  // Everything is validated: write under temporary names, then move into place.
  workspace.CreateDirectories();
  StagingDir staging(workspace.Ingest().dir);
  const IngestFiles files{staging.path()};
  WriteMissionInfo(survey.info, files.MissionInfo().string());
  WriteRigFile(survey.rig, files.Rig().string());
  WriteImageList(survey.pairs, files.Images().string());
  WriteCameraRingYaml(survey.ring, files.Ring().string());
  WriteRingImageList(survey.ring_frames, files.RingImages().string());
  WritePosePriors(survey.priors, files.PosePriors().string());
  WriteFixes(survey.fixes, files.Fixes().string());
  WritePosePriors(survey.navigation, files.Navigation().string());
  WriteFileAtomic(files.NavDiagnostics(), survey.nav_diagnostics.dump(2) + "\n");
  const ProductFiles products = workspace.Products();
  AtomicFile product_csv(products.TrajectoryNavigationCsv()), product_geojson(products.TrajectoryNavigationGeojson());
  WriteTrajectoryCsv(trajectory, product_csv.temp_path().string());
  WriteTrajectoryGeojson(trajectory, survey.info.name, product_geojson.temp_path().string());

  summary.wall_time_s = timer.ElapsedSeconds();
  StageManifest manifest;
  manifest.stage = "ingest";
  manifest.inputs = survey.inputs;
  manifest.outputs = workspace.IngestOutputs();
  IngestOptions effective = options;
  OptionTable table("ingest");
  effective.Bind(&table);
  manifest.options = table.Values();
  manifest.options["mission"] = folder.string();
  manifest.summary = {{"source", MissionSourceName(source)},      {"pairs", summary.num_pairs},
                      {"fixes_used", survey.num_fixes_used},     {"fixes_rejected", survey.num_fixes_rejected},
                      {"distance_m", summary.distance_m},        {"mean_sigma_h_m", summary.mean_sigma_h_m},
                      {"max_sigma_h_m", summary.max_sigma_h_m},  {"pose_priors_format_version", kPosePriorsFormatVersion},
                      {"trajectory_format_version", kTrajectoryFormatVersion}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, files.Manifest());
  staging.Commit();
  product_csv.Commit();
  product_geojson.Commit();
  const IngestFiles committed = workspace.Ingest();

  spdlog::info("{} pairs, {:.1f} m dead-reckoned, {} fixes used ({} rejected); prior sigma_h mean {:.2f} m, max {:.2f} m",
               summary.num_pairs, summary.distance_m, survey.num_fixes_used, survey.num_fixes_rejected,
               summary.mean_sigma_h_m, summary.max_sigma_h_m);
  spdlog::info("wrote {} and {}", committed.dir.string(), products.TrajectoryNavigationCsv().string());
  return summary;
}

}  // namespace seamap
