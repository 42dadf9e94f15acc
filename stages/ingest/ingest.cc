#include "seamap/ingest/ingest.h"

#include <cmath>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/trajectory.h"
#include "sources.h"

namespace seamap {

namespace {

// outside_root is compared with resolved paths: relative to what would be unclear.
bool CheckOutsideRoot(const IngestOptions& o, std::string* why) {
  if (o.outside_root.empty() || fs::path(o.outside_root).is_absolute()) return true;
  *why = "outside_root: expected an absolute folder, found '" + o.outside_root + "'";
  return false;
}

}  // namespace

const OptionTable& IngestOptions::Table() {
  static const OptionTable table = OptionTable("ingest", "reading a survey: pose priors, image list, rig and origin", {
      {"use_fixes", &IngestOptions::use_fixes, "", Range(), true,
       "use the USBL/GPS fixes to correct dead reckoning (false: pure dead-reckoned priors)"},
      {"check_images", &IngestOptions::check_images, "", Range(), true,
       "decode every image whole: it exists, is not truncated or corrupted, has 8- or 16-bit pixels of the "
       "calibrated size, and a pair's right image is not its left one"},
      {"threads", &IngestOptions::threads, "", Range::AtLeast(0), 0, "images decoded in parallel (0: all cores)"},
      {"outside_root", &IngestOptions::outside_root, "", Choices{}, "",
       "mission folder layout: a folder outside the mission whose files mission.yaml and the image index may also "
       "name (images on another disk, say); empty: only files inside the mission folder, symlinks resolved"},
      {"navigation", &IngestOptions::navigation, "", Choices{"auto", "sensors", "solution"}, "auto",
       "the navigation of a mission folder: auto (the raw sensors when mission.yaml lists them, else the logged "
       "solution nav.csv), sensors or solution"},
      {"fix_gate_chi2", &IngestOptions::fix_gate_chi2, "", Range::Above(0), 11.83,
       "reject a fix whose squared Mahalanobis distance from the filter's prediction exceeds this (chi-square, "
       "2 dof; 11.83 = 0.9973, \"3 sigma\")"},
      {"max_gap_s", &IngestOptions::max_gap_s, "s", Range::Above(0), 5.0,
       "raw sensors: report gaps between samples longer than this"},
      {"initial_sigma_h_m", &IngestOptions::initial_sigma_h_m, "m", Range::Above(0), 1.0,
       "1-sigma horizontal error of the start of a logged dead-reckoned solution or of "
       "navigation.initial_position"},
      {"acfr_sigma_h_m", &IngestOptions::acfr_sigma_h_m, "m", Range::Above(0), 1.0,
       "ACFR layout: 1-sigma of the imported SLAM positions"},
      {"acfr_sigma_depth_m", &IngestOptions::acfr_sigma_depth_m, "m", Range::Above(0), 0.1,
       "ACFR layout: 1-sigma of the imported SLAM depths"},
      {"acfr_sigma_angle_rad", &IngestOptions::acfr_sigma_angle_rad, "rad", Range::Above(0), 0.01,
       "ACFR layout: 1-sigma of the imported SLAM angles"},
  }).CrossCheck(CheckOutsideRoot);
  return table;
}

IngestOptions::IngestOptions() { Table().SetDefaults(this); }
// The mission is the command line's, not the table's (a run config is checked without one).
bool IngestOptions::Check(std::string* why) const {
  if (mission.empty()) return *why = "MISSION: a mission, ACFR or KITTI folder is required", false;
  return Table().Check(*this, why);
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

// The last guard against a wrong product: a navigation sample or pose prior
// that is not finite (a damaged record that no check caught) stops ingest,
// naming where the navigation came from and the time, before anything is written.
void CheckFinite(const ingest::Survey& survey) {
  auto finite = [](const PosePrior& p) {
    return std::isfinite(p.time_s) && p.position_ned_m.allFinite() && p.rpy_rad.allFinite() &&
           p.covariance.allFinite() && !std::isinf(p.altitude_m);  // altitude: NaN is "unknown"
  };
  for (const auto* list : {&survey.navigation, &survey.priors}) {
    for (const PosePrior& p : *list) {
      if (!p.has_prior || finite(p)) continue;
      const bool prior = list == &survey.priors;
      throw InputError(survey.inputs.empty() ? "" : survey.inputs.front().string(), 0,
                       fmt::format("the navigation solution is not finite at time {:.3f} s ({} {}): a damaged "
                                   "navigation record that the checks did not catch; please report it",
                                   p.time_s, prior ? "pose prior of pair" : "sample", p.index));
    }
  }
}

// The survey, validated: its images' headers only (`decode` false: the run's
// pre-check) or decoded whole.
ingest::Survey LoadAndValidate(const IngestOptions& options, bool decode) {
  CheckOptionsOrThrow(options);
  const fs::path folder = NormalizedPath(options.mission);
  const MissionSource source = ingest::DetectSource(folder);
  spdlog::info("{}: {} layout", folder.string(), MissionSourceName(source));
  ingest::Survey survey = source == MissionSource::kMission ? ingest::LoadMission(folder, options)
                          : source == MissionSource::kAcfr  ? ingest::LoadAcfr(folder, options)
                                                            : ingest::LoadKitti(folder, options);
  CheckFinite(survey);
  if (options.check_images) {
    ingest::CheckImages(survey, options.threads, decode);
  } else {
    spdlog::warn("image checks skipped (check_images: false)");
  }
  return survey;
}

}  // namespace

int CheckIngestInput(const IngestOptions& options) {
  return static_cast<int>(LoadAndValidate(options, /*decode=*/false).pairs.size());
}

IngestSummary RunIngest(const IngestOptions& options, const Workspace& workspace) {
  Timer timer = StartStage("ingest", options);
  ingest::Survey survey = LoadAndValidate(options, /*decode=*/true);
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
  StageManifest manifest("ingest", survey.inputs, workspace.IngestOutputs(), IngestOptions::Table().Values(options));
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
