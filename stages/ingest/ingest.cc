#include "seamap/ingest/ingest.h"

#include <cmath>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/stage.h"
#include "seamap/core/timer.h"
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
  static const OptionTable table =
      OptionTable(
          "ingest", "reading a survey: pose priors, image list, rig and origin",
          {
              {"use_fixes", &IngestOptions::use_fixes, "", Range(), true,
               "use the USBL/GPS fixes to correct dead reckoning (false: pure dead-reckoned priors)"},
              {"check_images", &IngestOptions::check_images, "", Range(), true,
               "decode every image whole: it exists, is not truncated or corrupted, has 8- or 16-bit pixels of the "
               "calibrated size, and a pair's right image is not its left one"},
              {"on_bad_image", &IngestOptions::on_bad_image, "", Choices{"skip", "fail"}, "skip",
               "a pair with a bad image (missing, unreadable, truncated, of the wrong size, blank, saturated, or not "
               "matching its partner): skip the pair (listed in work/ingest/skipped_images.json and the report, "
               "bridged by "
               "the navigation) or stop ingest (`seamap ingest --strict`)"},
              {"max_skipped_images", &IngestOptions::max_skipped_images, "", Range::Closed(0, 1), 0.1,
               "on_bad_image skip: more pairs skipped than this fraction stops ingest (damage that widespread is a "
               "wrong "
               "calibration, index or camera, not a damaged dive)"},
              {"blank_contrast", &IngestOptions::blank_contrast, "", Range::Closed(0, 1), 0.02,
               "an image whose 1st to 99th percentile spread is below this fraction of full scale is blank (a failed "
               "strobe, a lens cap)"},
              {"saturated_fraction", &IngestOptions::saturated_fraction, "", Range::Closed(0, 1), 0.5,
               "an image with more than this fraction of its pixels at full scale is saturated"},
              {"min_epipolar_fraction", &IngestOptions::min_epipolar_fraction, "", Range::Closed(0, 1), 0.3,
               "a pair whose corners, tracked from the left image into the right, lie on their epipolar lines less "
               "often "
               "than this does not match (0: no epipolar check)"},
              {"epipolar_tolerance_px", &IngestOptions::epipolar_tolerance_px, "px", Range::Above(0), 3.0,
               "distance from its epipolar line (rectified rows) within which a tracked corner matches"},
              {"max_range_ratio", &IngestOptions::max_range_ratio, "", Range::AtLeast(1), 1.5,
               "the stereo ranges of the epipolar check's corners (median over the survey) against the ranges that "
               "the navigation's altitude predicts for a flat seafloor: a ratio beyond this factor either way stops "
               "ingest (a baseline or focal length in another unit); no verdict without altitude"},
              {"on_bad_record", &IngestOptions::on_bad_record, "", Choices{"skip", "fail"}, "skip",
               "a damaged navigation record (unparseable, not finite, outside its physical range, time not after the "
               "previous one's, a position jump): skip it (listed in nav_diagnostics.json and the report; a log left "
               "unable "
               "to carry the solution is still an error) or stop ingest (`seamap ingest --strict`)"},
              {"max_bad_records", &IngestOptions::max_bad_records, "", Range::Closed(0, 1), 0.1,
       "on_bad_record skip: a log with more damaged records than this fraction stops ingest (it is of another "
       "format or unit, not damaged; logs of 20 records or more; DVL dropouts and NMEA before the first date do "
       "not count)"},
      {"max_speed_mps", &IngestOptions::max_speed_mps, "m/s", Range::Above(0), 20.0,
               "logged solution (nav.csv): a position further from the last good one than this speed allows is a jump"},
              {"threads", &IngestOptions::threads, "", Range::AtLeast(0), 0,
               "images decoded in parallel (0: all cores)"},
              {"outside_root", &IngestOptions::outside_root, "", Choices{}, "",
               "mission folder layout: a folder outside the mission whose files mission.yaml and the image index may "
               "also "
               "name (images on another disk, say); empty: only files inside the mission folder, symlinks resolved"},
              {"navigation", &IngestOptions::navigation, "", Choices{"auto", "sensors", "solution"}, "auto",
               "the navigation of a mission folder: auto (the raw sensors when mission.yaml lists them, else the "
               "logged "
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
          })
          .CrossCheck(CheckOutsideRoot);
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

// The pairs of `bad` out of the survey (ingest.on_bad_image skip), each
// logged and listed with the navigation's position at its time; or, when the
// policy is to fail or the damage is too widespread, an InputError naming
// the first bad image.
std::vector<SkippedPair> SkipBadPairs(const std::vector<ingest::BadPair>& bad, const IngestOptions& options,
                                      ingest::Survey* survey) {
  if (bad.empty()) return {};
  const size_t n = survey->pairs.size();
  const ingest::BadPair& first = bad.front();
  if (options.on_bad_image == "fail") throw InputError(first.path, 0, first.why + " (ingest.on_bad_image: fail)");
  if (bad.size() == n || static_cast<double>(bad.size()) > options.max_skipped_images * n) {
    throw InputError(first.path, 0,
                     fmt::format("{} ({} of {} pairs have a bad image, more than ingest.max_skipped_images {:.0f} % "
                                 "allows: is the calibration, the index or the camera wrong?)",
                                 first.why, bad.size(), n, 100 * options.max_skipped_images));
  }
  std::vector<SkippedPair> skipped;
  std::vector<bool> drop(n, false);
  for (const ingest::BadPair& b : bad) {
    spdlog::warn("{}: {}; pair skipped", b.path, b.why);
    const PosePrior& prior = survey->priors[b.pair];
    SkippedPair s{b.ring ? survey->ring_source : survey->pair_source,
                  b.ring ? survey->ring_lines[b.pair] : survey->pair_lines[b.pair],
                  survey->pairs[b.pair].time_s,
                  b.path,
                  b.why,
                  std::nullopt,
                  survey->pairs[b.pair].left};
    if (prior.has_prior) s.north_east_m = prior.position_ned_m.head<2>();
    skipped.push_back(std::move(s));
    drop[b.pair] = true;
  }
  // Keep the rest, renumbered.
  auto keep = [&](auto* list) {
    if (list->empty()) return;  // no camera ring
    SEAMAP_CHECK(list->size() == n);
    size_t k = 0;
    for (size_t i = 0; i < n; ++i) {
      if (drop[i]) continue;
      if (k != i) (*list)[k] = std::move((*list)[i]);  // not onto itself: that empties a string
      ++k;
    }
    list->resize(k);
  };
  keep(&survey->pairs);
  keep(&survey->priors);
  keep(&survey->pair_lines);
  keep(&survey->ring_frames);
  keep(&survey->ring_lines);
  for (size_t i = 0; i < survey->pairs.size(); ++i)
    survey->pairs[i].index = survey->priors[i].index = static_cast<int>(i);
  for (size_t i = 0; i < survey->ring_frames.size(); ++i) survey->ring_frames[i].index = static_cast<int>(i);
  spdlog::warn("{} of {} pairs skipped for a bad image (listed in skipped_images.json and the report)", bad.size(), n);
  return skipped;
}

// The survey, validated: its images' headers only (`decode` false: the run's
// pre-check) or decoded whole; the pairs with a bad image skipped (listed in
// `skipped`) or an error, as ingest.on_bad_image says.
ingest::Survey LoadAndValidate(const IngestOptions& options, bool decode, std::vector<SkippedPair>* skipped) {
  CheckOptionsOrThrow(options);
  const fs::path folder = NormalizedPath(options.mission);
  const MissionSource source = ingest::DetectSource(folder);
  spdlog::info("{}: {} layout", folder.string(), MissionSourceName(source));
  ingest::Survey survey = source == MissionSource::kMission ? ingest::LoadMission(folder, options)
                          : source == MissionSource::kAcfr  ? ingest::LoadAcfr(folder, options)
                                                            : ingest::LoadKitti(folder, options);
  CheckFinite(survey);
  if (options.check_images) {
    const ingest::ImageLimits limits{decode,
                                     options.on_bad_image == "fail",
                                     options.blank_contrast,
                                     options.saturated_fraction,
                                     options.epipolar_tolerance_px,
                                     options.min_epipolar_fraction,
                                     options.max_range_ratio};
    *skipped = SkipBadPairs(ingest::CheckImages(survey, options.threads, limits), options, &survey);
  } else {
    spdlog::warn("image checks skipped (check_images: false)");
  }
  return survey;
}

}  // namespace

int CheckIngestInput(const IngestOptions& options) {
  std::vector<SkippedPair> skipped;
  return static_cast<int>(LoadAndValidate(options, /*decode=*/false, &skipped).pairs.size());
}

IngestSummary RunIngest(const IngestOptions& options, const Workspace& workspace) {
  Timer timer = StartStage("ingest", options);
  std::vector<SkippedPair> skipped;
  ingest::Survey survey = LoadAndValidate(options, /*decode=*/true, &skipped);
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
  WriteSkippedPairs(skipped, files.SkippedImages().string());
  const ProductFiles products = workspace.Products();
  AtomicFile product_csv(products.TrajectoryNavigationCsv()), product_geojson(products.TrajectoryNavigationGeojson());
  WriteTrajectoryCsv(trajectory, product_csv.temp_path().string());
  WriteTrajectoryGeojson(trajectory, survey.info.name, product_geojson.temp_path().string());

  summary.wall_time_s = timer.ElapsedSeconds();
  StageManifest manifest("ingest", survey.inputs, workspace.IngestOutputs(), IngestOptions::Table().Values(options));
  manifest.options["mission"] = folder.string();
  manifest.summary = {{"source", MissionSourceName(source)},
                      {"pairs", summary.num_pairs},
                      {"fixes_used", survey.num_fixes_used},
                      {"fixes_rejected", survey.num_fixes_rejected},
                      {"distance_m", summary.distance_m},
                      {"mean_sigma_h_m", summary.mean_sigma_h_m},
                      {"max_sigma_h_m", summary.max_sigma_h_m},
                      {"skipped_pairs", skipped.size()},
                      {"pose_priors_format_version", kPosePriorsFormatVersion},
                      {"trajectory_format_version", kTrajectoryFormatVersion}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, files.Manifest());
  staging.Commit();
  product_csv.Commit();
  product_geojson.Commit();
  const IngestFiles committed = workspace.Ingest();

  spdlog::info(
      "{} pairs, {:.1f} m dead-reckoned, {} fixes used ({} rejected); prior sigma_h mean {:.2f} m, max {:.2f} m",
      summary.num_pairs, summary.distance_m, survey.num_fixes_used, survey.num_fixes_rejected, summary.mean_sigma_h_m,
      summary.max_sigma_h_m);
  spdlog::info("wrote {} and {}", committed.dir.string(), products.TrajectoryNavigationCsv().string());
  return summary;
}

}  // namespace seamap
