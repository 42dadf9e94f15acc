#include "seamap/odometry/odometry.h"

#include <cmath>
#include <future>
#include <map>
#include <optional>
#include <random>
#include <unordered_map>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "frontend.h"
#include "seamap/camera/stereo_motion.h"
#include "multicam.h"
#include "spbm.h"
#include "window.h"
#include "odometry_output.h"
#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

namespace {

using odometry::FrontEndOptions;
using odometry::WindowOptions;

// A field of the front end's (the window's) options, as a row of the stage's table.
template <typename F>
MemberPath<OdometryOptions, F> InFrontEnd(F FrontEndOptions::*field) {
  return Member(&OdometryOptions::frontend, field);
}
template <typename F>
MemberPath<OdometryOptions, F> InWindow(F WindowOptions::*field) {
  return Member(&OdometryOptions::window, field);
}

bool CheckDisparities(const OdometryOptions& o, std::string* why) {
  if (o.frontend.max_disparity_px > o.frontend.min_disparity_px) return true;
  *why = "max_disparity_px: expected > min_disparity_px (" + FormatOptionNumber(o.frontend.min_disparity_px, false) +
         "), found " + FormatOptionNumber(o.frontend.max_disparity_px, false);
  return false;
}

}  // namespace

const OptionTable& OdometryOptions::Table() {
  static const OptionTable table = OptionTable("odometry", "stereo odometry of consecutive pairs (after ingest)", {
      {"features", InFrontEnd(&FrontEndOptions::features), "", Choices{"klt", "orb", "sift"}, "klt",
       "feature front end: klt (FAST corners tracked by KLT), orb or sift (descriptor matching)"},
      {"rescue_features", InFrontEnd(&FrontEndOptions::rescue_features), "", Choices{"sift", "orb", "none"}, "orb",
       "klt: a pair whose tracking fails or is weak (a fast turn) is matched again with these rotation-invariant "
       "descriptors (none: not matched again)"},
      {"rescue_below_fraction", &OdometryOptions::rescue_below_fraction, "", Range::Closed(0, 1), 0.25,
       "klt: a pair whose edge has fewer inliers than this fraction of the previous pair's features (those there "
       "were to track) is matched again with rescue_features (0: failed edges only)"},
      {"objective", &OdometryOptions::objective, "", Choices{"reprojection", "ml3d", "spbm", "multicam"},
       "reprojection",
       "two-pair motion: reprojection (two-pair stereo bundle adjustment), ml3d (ML 3D registration of the "
       "triangulated points), spbm (point-cloud back-mapping: far features for rotation, near for translation, "
       "iterated EKF) or multicam (the camera ring's monocular motions voted on, scale from the stereo pair; "
       "needs camera_ring)"},
      {"loss", &OdometryOptions::loss, "", Choices{"huber", "cauchy", "none"}, "huber", "robust loss"},
      {"loss_scale", &OdometryOptions::loss_scale, "sigmas", Range::Above(0), 2.0, "robust loss scale"},
      {"max_features", InFrontEnd(&FrontEndOptions::max_features), "", Range::AtLeast(20), 1200, "features per image"},
      {"bucket_px", InFrontEnd(&FrontEndOptions::bucket_px), "px", Range::AtLeast(8), 48, "bucketing cell size"},
      {"per_bucket", InFrontEnd(&FrontEndOptions::per_bucket), "", Range::AtLeast(1), 4,
       "features kept per bucketing cell"},
      {"fast_threshold", InFrontEnd(&FrontEndOptions::fast_threshold), "grey levels", Range::Closed(1, 255), 15,
       "FAST corner threshold"},
      {"min_disparity_px", InFrontEnd(&FrontEndOptions::min_disparity_px), "px", Range::Above(0), 0.5,
       "smallest stereo disparity accepted"},
      {"max_disparity_px", InFrontEnd(&FrontEndOptions::max_disparity_px), "px", Range::Above(0), 256,
       "largest stereo disparity accepted, above min_disparity_px"},
      {"sigma_px", &OdometryOptions::sigma_px, "px", Range::Above(0), 0.5, "1-sigma of a feature position"},
      {"disparity_offset_px", InFrontEnd(&FrontEndOptions::disparity_offset_px), "px", Range(), 0.0,
       "added to every measured disparity (a known rectification bias)"},
      {"estimate_disparity_offset", &OdometryOptions::estimate_disparity_offset, "", Range(), true,
       "reprojection objective: estimate the stereo pair's disparity offset with each motion and apply the "
       "running estimate to later triangulations"},
      {"window_size", InWindow(&WindowOptions::size), "", Range::AtLeast(2), 6,
       "pairs in the sliding-window bundle adjustment (2: the two-pair estimates only)"},
      {"window_max_points", InWindow(&WindowOptions::max_points), "", Range::AtLeast(10), 1000,
       "points in the sliding-window adjustment at most"},
      {"window_offset_sigma_px", InWindow(&WindowOptions::offset_sigma_px), "px", Range::Above(0), 0.05,
       "prior on the disparity offset per window about the previous window's estimate (a slow random walk)"},
      {"ransac_iterations", &OdometryOptions::ransac_iterations, "", Range::AtLeast(10), 200,
       "RANSAC iterations at most"},
      {"inlier_chi2", &OdometryOptions::inlier_chi2, "", Range::Above(0), 7.81,
       "Mahalanobis inlier gate of a 3D correspondence (chi-square, 3 dof)"},
      {"min_inliers", &OdometryOptions::min_inliers, "", Range::AtLeast(3), 15, "an edge with fewer inliers fails"},
      {"use_navigation", &OdometryOptions::use_navigation, "", Range(), true,
       "the navigation prior's motion (when the mission has one) predicts each pair's motion for tracking, gates "
       "the edges and covers failed ones; false: vision alone (constant velocity predicts, failed steps repeat "
       "the previous one)"},
      {"nav_sigma_m", &OdometryOptions::nav_sigma_m, "m", Range::Above(0), 0.05,
       "consistency with the navigation prior's motion: 1-sigma of its relative translation, plus "
       "nav_sigma_fraction of the step length"},
      {"nav_sigma_fraction", &OdometryOptions::nav_sigma_fraction, "", Range::AtLeast(0), 0.05,
       "the fraction of the step length added to nav_sigma_m"},
      {"nav_sigma_rad", &OdometryOptions::nav_sigma_rad, "rad", Range::Above(0), 0.01,
       "1-sigma of the navigation prior's relative rotation per axis"},
      {"nav_gate_chi2", &OdometryOptions::nav_gate_chi2, "", Range::Above(0), 22.46,
       "edges farther from the navigation prior's motion are flagged inconsistent (chi-square, 6 dof)"},
  }).CrossCheck(CheckDisparities);
  return table;
}

OdometryOptions::OdometryOptions() { Table().SetDefaults(this); }
bool OdometryOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace odometry {
namespace {

Pair Load(const ImagePair& p, const std::vector<std::string>& ring) {
  Timer t;
  Pair out;
  out.left = cv::imread(p.left, cv::IMREAD_GRAYSCALE);
  out.right = cv::imread(p.right, cv::IMREAD_GRAYSCALE);
  if (out.left.empty()) throw IoError(p.left, "cannot read image");
  if (out.right.empty()) throw IoError(p.right, "cannot read image");
  for (const std::string& path : ring) {
    out.ring.push_back(cv::imread(path, cv::IMREAD_GRAYSCALE));
    if (out.ring.back().empty()) throw IoError(path, "cannot read image");
  }
  out.decode_s = t.ElapsedSeconds();
  return out;
}

// Reads ingest's outputs; throws InputError for fewer than 2 pairs or a
// prior count that differs from the pair count.
OdometryInput ReadOdometryInput(const Workspace& workspace) {
  OdometryInput in;
  in.ingest = workspace.Ingest();
  in.pairs = ReadImageList(in.ingest.Images().string());
  in.rig = ReadRigFile(in.ingest.Rig().string());
  in.priors = ReadPosePriors(in.ingest.PosePriors().string());
  in.info = ReadMissionInfo(in.ingest.MissionInfo().string());
  if (in.pairs.size() < 2) throw InputError(in.ingest.Images().string(), 0, "odometry needs at least 2 image pairs");
  if (in.priors.size() != in.pairs.size()) {
    throw InputError(in.ingest.PosePriors().string(), 0,
                     fmt::format("{} priors for {} pairs in {}", in.priors.size(), in.pairs.size(),
                                 in.ingest.Images().string()));
  }
  return in;
}

// Reads ingest's camera ring; throws InputError when the survey has none or
// its rows are not `num_pairs`.
CameraRing ReadCameraRing(const IngestFiles& ingest, size_t num_pairs) {
  CameraRing ring;
  ring.cameras = ReadCameraRingYaml(ingest.Ring().string());
  ring.frames = ReadRingImageList(ingest.RingImages().string());
  if (ring.cameras.empty()) {
    throw InputError(ingest.Ring().string(), 0,
                     "objective multicam needs a camera ring (camera_ring in the mission); this survey has none");
  }
  if (ring.frames.size() != num_pairs) {
    throw InputError(ingest.RingImages().string(), 0,
                     fmt::format("{} ring rows for {} pairs", ring.frames.size(), num_pairs));
  }
  return ring;
}

// The options of the stereo front end, of the camera ring's odometry, of the
// sliding window and of spbm, from the stage's.
odometry::FrontEndOptions FrontEndOptionsOf(const OdometryOptions& options) {
  odometry::FrontEndOptions fo = options.frontend;
  fo.sigma_px = options.sigma_px;
  return fo;
}

// The two-pair motion's options. multicam: the stereo pair's reprojection
// estimate gives the ring's scale. `windowed`: the sliding-window adjustment
// estimates the disparity offset itself; the two-pair estimates then take
// the window's.
MotionOptions MotionOptionsOf(const OdometryOptions& options, bool multicam, bool windowed) {
  MotionOptions mo;
  mo.objective = multicam ? "reprojection" : options.objective;
  mo.loss = options.loss;
  mo.loss_scale = options.loss_scale;
  mo.sigma_px = options.sigma_px;
  mo.ransac_iterations = options.ransac_iterations;
  mo.inlier_chi2 = options.inlier_chi2;
  mo.min_inliers = options.min_inliers;
  mo.estimate_offset = options.estimate_disparity_offset && !windowed;
  return mo;
}

odometry::MultiCameraOptions MultiCameraOptionsOf(const OdometryOptions& options) {
  odometry::MultiCameraOptions mco;
  mco.sigma_px = options.sigma_px;
  mco.min_inliers = options.min_inliers;
  return mco;
}

odometry::WindowOptions WindowOptionsOf(const OdometryOptions& options) {
  odometry::WindowOptions wo = options.window;
  wo.sigma_px = options.sigma_px;
  wo.loss = options.loss;
  wo.loss_scale = options.loss_scale;
  // The window is a reprojection adjustment whatever the two-pair objective.
  wo.estimate_offset = options.estimate_disparity_offset;
  return wo;
}

odometry::SpbmOptions SpbmOptionsOf(const OdometryOptions& options) {
  odometry::SpbmOptions so;
  so.inlier_chi2 = options.inlier_chi2;
  so.min_inliers = options.min_inliers;
  so.ransac_iterations = options.ransac_iterations;
  return so;
}

// The rectified pair's pinhole and baseline.
RectifiedCamera RectifiedCameraOf(const StereoRectification& rect) {
  return {rect.rectified.fx, rect.rectified.fy, rect.rectified.cx, rect.rectified.cy, rect.baseline_m};
}

// Keeps the observations of tracks seen in two pairs or more, in pair order
// (a rescued pair adds observations to the pair before it).
FeatureTracks KeepTracks(const std::vector<TrackObservation>& observations) {
  std::map<int64_t, int> length;
  for (const TrackObservation& o : observations) ++length[o.track];
  FeatureTracks tracks;
  for (const TrackObservation& o : observations) {
    if (length[o.track] >= 2) tracks.kept.push_back(o);
  }
  std::stable_sort(tracks.kept.begin(), tracks.kept.end(),
                   [](const auto& a, const auto& b) { return a.pair < b.pair; });
  tracks.num_tracks = length.size();
  return tracks;
}

}  // namespace

OdometryRun::OdometryRun(const OdometryOptions& options, const Workspace& workspace)
    : options_(options),
      workspace_(workspace),
      input_(ReadOdometryInput(workspace)),
      front_(input_.rig.stereo, FrontEndOptionsOf(options)),
      camera_(RectifiedCameraOf(front_.rectification())),
      multicam_(options.objective == "multicam"),
      windowed_(options.window.size > 2),
      motion_options_(MotionOptionsOf(options, multicam_, windowed_)),
      ring_(multicam_ ? ReadCameraRing(input_.ingest, input_.pairs.size()) : CameraRing()),
      ring_vo_(ring_.cameras, MultiCameraOptionsOf(options)),
      rect_from_left_(front_.rectification().rect_left_from_left.RotationMatrix()),
      s_rect_(front_.rectification().rect_left_from_left.rotation, Eigen::Vector3d::Zero()),
      method_(options.frontend.features + "+" + options.objective + (options.window.size > 2 ? "+window" : "")),
      rng_(12345),
      offset_mean_(options.frontend.disparity_offset_px),
      window_options_(WindowOptionsOf(options)),
      window_(camera_, window_options_),
      spbm_(camera_, options.sigma_px, SpbmOptionsOf(options)),
      window_pose_(input_.pairs.size()) {
  summary_.num_pairs = static_cast<int>(input_.pairs.size());
}

// Pair i's ring images to decode (none without multicam).
std::vector<std::string> OdometryRun::RingImages(size_t i) const {
  return multicam_ ? ring_.frames[i].images : std::vector<std::string>{};
}

// Pair i's left camera in the vehicle frame.
Rigid3 OdometryRun::Mount(size_t i) const {
  return input_.pairs[i].VehicleFromCamera(input_.rig.vehicle_from_camera);
}

// A feature's observation in pair i, in the raw images, for the tracks file.
void OdometryRun::Observe(const odometry::StereoFeature& f, size_t i) {
  const Eigen::Vector2d l = front_.RawLeft(f.left), r = front_.RawRight({f.right_u, f.left.y()});
  observations_.push_back({f.track, static_cast<int>(i), l.x(), l.y(), r.x(), r.y()});
}

// Whether the navigation prior's motion from pair i-1 to pair i is there and used.
bool OdometryRun::Navigated(size_t i) const {
  return options_.use_navigation && input_.priors[i - 1].has_prior && input_.priors[i].has_prior;
}

// The navigation prior's motion from pair i-1 to pair i (left camera frames).
Rigid3 OdometryRun::PriorMotion(size_t i) const {
  const std::vector<PosePrior>& priors = input_.priors;
  return (priors[i - 1].WorldFromVehicle() * Mount(i - 1)).Inverse() * (priors[i].WorldFromVehicle() * Mount(i));
}

// The covariance of the navigation prior's motion between two pairs, as
// the options model it.
Matrix6d OdometryRun::PriorCovariance(const Rigid3& prior) const {
  const double st = options_.nav_sigma_m + options_.nav_sigma_fraction * prior.translation.norm();
  Matrix6d c = Matrix6d::Zero();
  c.diagonal() << Eigen::Vector3d::Constant(options_.nav_sigma_rad * options_.nav_sigma_rad),
      Eigen::Vector3d::Constant(st * st);
  return c;
}

// The chi-square of a motion (rectified frames) against the navigation
// prior's; false (the edge flagged inconsistent) above the gate.
bool OdometryRun::ConsistentWithNavigation(const MotionEstimate& m, size_t i, OdometryEdge* e) const {
  if (!Navigated(i)) return true;
  const Rigid3 motion = s_rect_.Inverse() * m.to_in_from * s_rect_;
  const Matrix6d covariance = RotateCovariance(m.covariance, rect_from_left_.transpose());
  const Rigid3 prior = PriorMotion(i);
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = RotationVector(motion.rotation * prior.rotation.inverse());
  d.tail<3>() = motion.translation - prior.translation;
  e->nav_chi2 = d.dot((PriorCovariance(prior) + covariance).ldlt().solve(d));
  if (e->nav_chi2 <= options_.nav_gate_chi2) return true;
  e->status = EdgeStatus::kInconsistent;
  e->reason = fmt::format("disagrees with the navigation prior (chi-square {:.1f} > {:.1f})", e->nav_chi2,
                          options_.nav_gate_chi2);
  e->to_in_from = m.to_in_from;
  e->covariance = m.covariance;
  return false;
}

// After a failed or inconsistent edge the window restarts at pair i: the
// two pairs are not connected.
void OdometryRun::RestartWindow(size_t i) {
  spbm_.Reset();
  window_.Reset();
  segment_of_.clear();
  window_pose_[i] = Rigid3::Identity();
  window_.Add(static_cast<int>(i), window_pose_[i], {});
}

// Waits for the running window adjustment (if any) and applies its result:
// the disparity offset, and the adjusted motion of every edge inside the window.
void OdometryRun::ApplyWindow() {
  if (!adjusting_.valid()) return;
  const Adjusted r = adjusting_.get();
  summary_.window_s += r.seconds;
  if (!r.ok) return;
  offset_mean_ = r.offset;
  if (r.variance > 0) offset_info_ = 1.0 / r.variance;
  const std::vector<int> frames = window_.Frames();
  for (int f : frames) window_pose_[static_cast<size_t>(f)] = window_.Pose(f);
  for (size_t k = 1; k < frames.size(); ++k) {
    edges_[static_cast<size_t>(frames[k] - 1)].to_in_from =
        window_pose_[static_cast<size_t>(frames[k - 1])].Inverse() * window_pose_[static_cast<size_t>(frames[k])];
  }
  if (window_options_.estimate_offset) front_.SetDisparityOffset(offset_mean_);
}

// Starts the window's adjustment after pair i (the variance of the offset
// only after the last pair), about the current offset estimate.
void OdometryRun::StartWindowAdjustment(size_t i) {
  const bool last = i + 1 == input_.pairs.size();
  const double prior = offset_mean_;
  adjusting_ = std::async(std::launch::async, [&window = window_, prior, last]() {
    Adjusted r;
    Timer t;
    r.offset = prior;
    r.ok = window.Optimize(&r.offset, last ? &r.variance : nullptr);
    r.seconds = t.ElapsedSeconds();
    return r;
  });
}

// The two-pair motion from matched features of two frames (`to` is pair i's).
MotionEstimate OdometryRun::Estimate(const odometry::Frame& from, const odometry::Frame& to,
                                     const std::vector<odometry::Match>& found, size_t i) {
  std::vector<Correspondence>& c = correspondences_;
  c.clear();
  for (const odometry::Match& m : found) {
    const odometry::StereoFeature& a = from.features[m.from];
    const odometry::StereoFeature& b = to.features[m.to];
    Correspondence k;
    k.obs_from = {a.left.x(), a.left.y(), a.right_u};
    k.obs_to = {b.left.x(), b.left.y(), b.right_u};
    k.p_from = a.point.point;
    k.p_to = b.point.point;
    k.c_from = a.point.covariance;
    k.c_to = b.point.covariance;
    c.push_back(k);
  }
  motion_options_.offset_px = offset_mean_;
  if (options_.objective == "spbm") {
    std::vector<int64_t> tracks;
    for (const odometry::Match& k : found) tracks.push_back(to.features[k.to].track);
    std::optional<Rigid3> nav;
    Matrix6d nav_covariance;
    if (Navigated(i)) {
      const Rigid3 p = PriorMotion(i);
      nav = s_rect_ * p * s_rect_.Inverse();
      nav_covariance = RotateCovariance(PriorCovariance(p), rect_from_left_);
    }
    return spbm_.Estimate(c, tracks, nav ? &*nav : nullptr, nav ? &nav_covariance : nullptr, &rng_);
  }
  return EstimateMotion(c, camera_, motion_options_, &rng_);
}

// Decodes the pairs (the next one while this one is processed), tracks their
// features and estimates each edge; the last window adjustment is applied.
void OdometryRun::TrackPairs() {
  const std::vector<ImagePair>& pairs = input_.pairs;
  const StereoRig& stereo = input_.rig.stereo;
  Progress progress("odometry pairs", static_cast<int64_t>(pairs.size()));
  std::future<Pair> next = std::async(std::launch::async, Load, pairs[0], RingImages(0));
  for (size_t i = 0; i < pairs.size(); ++i) {
    Pair images = next.get();
    if (i + 1 < pairs.size()) next = std::async(std::launch::async, Load, pairs[i + 1], RingImages(i + 1));
    summary_.decode_s += images.decode_s;
    if (images.left.cols != stereo.left.width || images.left.rows != stereo.left.height) {
      throw InputError(pairs[i].left, 0, fmt::format("image is {}x{}, the calibration says {}x{}", images.left.cols,
                                                     images.left.rows, stereo.left.width, stereo.left.height));
    }
    TrackFeatures(i, images);
    if (i == 0) RestartWindow(0);  // the first window starts here
    if (i == 0 && multicam_) ring_vo_.Process(images.ring, 0.0, 0.0);  // detects only
    if (i > 0) EstimateEdge(i, images);
    std::swap(previous_, current_);
    progress.Tick();
  }
  ApplyWindow();
  progress.Finish();
}

// Pair i's stereo features into `current_`, tracked or matched from pair
// i-1's (`previous_`, matches in `matches_`), and their observations.
void OdometryRun::TrackFeatures(size_t i, const Pair& images) {
  // Motion prior for the tracker (rectified frames): the navigation's, else
  // the previous edge's (constant velocity).
  std::optional<Rigid3> predicted;
  if (i > 0 && Navigated(i)) {
    predicted = s_rect_ * PriorMotion(i) * s_rect_.Inverse();
  } else if (i > 1 && edges_.back().status == EdgeStatus::kOk) {
    predicted = edges_.back().to_in_from;
  }
  Timer t_front;
  front_.Process(images.left, images.right, i > 0 ? &previous_ : nullptr, predicted ? &*predicted : nullptr,
                 &current_, &matches_);
  summary_.frontend_s += t_front.ElapsedSeconds();
  for (const odometry::StereoFeature& f : current_.features) Observe(f, i);
}

// The edge from pair i-1 to pair i: its two-pair motion (matched again when
// weak, the camera ring's with multicam), the running disparity offset,
// the navigation gate and the window; appended to `edges_`.
void OdometryRun::EstimateEdge(size_t i, const Pair& images) {
  Timer t_motion;
  MotionEstimate m = Estimate(previous_, current_, matches_, i);
  double rescue_s = 0;  // counted with the front end
  const bool weak =
      !m.ok || m.inliers < options_.rescue_below_fraction * static_cast<double>(previous_.features.size());
  if (weak && !multicam_ && options_.frontend.features == "klt" && options_.frontend.rescue_features != "none") {
    rescue_s = RescueWeakEdge(i, &m);
  }
  if (multicam_) RingMotion(i, images.ring, &m);
  if (m.ok && !windowed_ && options_.objective == "reprojection" && options_.estimate_disparity_offset &&
      m.offset_variance > 0) {
    // Information-weighted running mean of the per-edge estimates.
    offset_info_ += 1.0 / m.offset_variance;
    offset_sum_ += m.offset_px / m.offset_variance;
    offset_mean_ = offset_sum_ / offset_info_;
    front_.SetDisparityOffset(offset_mean_);
  }
  OdometryEdge e = NewEdge(i, m);
  ApplyWindow();
  if (!m.ok) {
    e.status = EdgeStatus::kFailed;
    e.reason = m.reason;
    spdlog::warn("pairs {} -> {}: odometry failed: {}", i - 1, i, m.reason);
    RestartWindow(i);
  } else if (!ConsistentWithNavigation(m, i, &e)) {
    spdlog::warn("pairs {} -> {}: {}", i - 1, i, e.reason);
    RestartWindow(i);
  } else {
    e.to_in_from = m.to_in_from;
    e.covariance = m.covariance;
    ContinueWindowSegments(i, m);
  }
  edges_.push_back(e);
  if (windowed_ && e.status == EdgeStatus::kOk) StartWindowAdjustment(i);
  summary_.motion_s += t_motion.ElapsedSeconds() - rescue_s;
}

// A failed or weak edge (few inliers for the features there were to
// track: a fast turn the prediction missed) is tried again: both frames
// matched from scratch with rotation-invariant descriptors give a
// coarse motion, and the features are tracked again from it (into the
// current image with the rotation taken out). The edge with the most
// inliers of the two trackings is kept in `m` (the descriptors' own motion
// only when both failed: descriptor keypoints are less precise). Returns
// the seconds spent.
double OdometryRun::RescueWeakEdge(size_t i, MotionEstimate* m) {
  const Timer t_rescue;
  const bool first_ok = m->ok;
  const std::string first_reason = m->ok ? fmt::format("{} inliers", m->inliers) : m->reason;
  odometry::Frame previous_described, current_described;
  std::vector<odometry::Match> described;
  front_.Rescue(previous_, current_, &previous_described, &current_described, &described);
  ++summary_.rescued;
  const MotionEstimate coarse = Estimate(previous_described, current_described, described, i);
  std::string outcome = coarse.ok ? fmt::format("{} inliers", coarse.inliers) : coarse.reason;
  if (coarse.ok) {
    const MotionEstimate first = *m;
    const std::vector<odometry::StereoFeature> first_features = current_.features;
    const std::vector<odometry::Match> first_matches = matches_;
    front_.Track(&previous_, &coarse.to_in_from, &current_, &matches_);
    const MotionEstimate again = Estimate(previous_, current_, matches_, i);
    // The current pair's observations give way to the kept features'.
    while (!observations_.empty() && observations_.back().pair == static_cast<int>(i)) observations_.pop_back();
    if (again.ok && (!first.ok || again.inliers >= first.inliers)) {
      *m = again;
      outcome += fmt::format("; tracked again from it: {} inliers (kept)", again.inliers);
    } else if (first.ok) {
      *m = first;
      current_.features = first_features;
      matches_ = first_matches;
      outcome += fmt::format("; tracked again from it: {}; the first tracking kept",
                             again.ok ? fmt::format("{} inliers", again.inliers) : again.reason);
    } else {
      // The edge is the descriptors'; so are the two pairs' features
      // (the previous pair's join its tracks).
      *m = coarse;
      previous_.features = previous_described.features;
      current_ = current_described;
      matches_ = described;
      for (const odometry::Match& k : matches_) Observe(previous_.features[k.from], i - 1);
      outcome += fmt::format("; tracked again from it: {}; the descriptors' motion kept", again.reason);
    }
    for (const odometry::StereoFeature& f : current_.features) Observe(f, i);
  }
  spdlog::info("pairs {} -> {}: tracking {} ({}); descriptor matching: {}", i - 1, i,
               first_ok ? "weak" : "failed", first_reason, outcome);
  const double rescue_s = t_rescue.ElapsedSeconds();
  summary_.frontend_s += rescue_s;
  return rescue_s;
}

// multicam: the edge's motion `m` becomes the ring's, scaled by the stereo
// pair's step (else the navigation's); failed when the ring's fails.
void OdometryRun::RingMotion(size_t i, const std::vector<cv::Mat>& images, MotionEstimate* m) {
  const Rigid3 m_from = Mount(i - 1), m_to = Mount(i);
  double length = 0, length_sigma = 0;
  if (m->ok) {
    const Rigid3 vehicle = m_from * (s_rect_.Inverse() * m->to_in_from * s_rect_) * m_to.Inverse();
    length = vehicle.translation.norm();
    // The step's direction in the rectified frame, where the covariance is.
    const Eigen::Vector3d d = rect_from_left_ * (m_from.rotation.inverse() * vehicle.translation.normalized());
    length_sigma = std::sqrt(std::max(1e-12, d.dot(m->covariance.bottomRightCorner<3, 3>() * d)));
  } else if (Navigated(i)) {
    length = (m_from * PriorMotion(i) * m_to.Inverse()).translation.norm();
    length_sigma = options_.nav_sigma_m + options_.nav_sigma_fraction * length;
  }
  // The tracking's seed: the stereo motion (else the navigation's), the
  // seafloor at the altitude (else at the stereo points' median depth).
  std::optional<Rigid3> seed;
  if (m->ok) {
    seed = m_from * (s_rect_.Inverse() * m->to_in_from * s_rect_) * m_to.Inverse();
  } else if (Navigated(i)) {
    seed = m_from * PriorMotion(i) * m_to.Inverse();
  }
  const PosePrior& prior = input_.priors[i - 1];
  double ground = std::isfinite(prior.altitude_m) ? prior.altitude_m : 0.0;
  if (!(ground > 0) && !previous_.features.empty()) {
    std::vector<double> z;
    for (const odometry::StereoFeature& f : previous_.features) z.push_back(f.point.point.z());
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    ground = z[z.size() / 2] + m_from.translation.z();
  }
  const odometry::MultiCameraResult r = ring_vo_.Process(images, length, length_sigma, seed ? &*seed : nullptr, ground);
  if (!r.ok) {
    m->ok = false;
    m->reason = "camera ring: " + r.reason;
    return;
  }
  const Rigid3 left = m_from.Inverse() * r.motion * m_to;
  m->to_in_from = s_rect_ * left * s_rect_.Inverse();
  // Covariance from the vehicle frame to the left camera's (rotation
  // left-perturbed, translation additive), then to the rectified frame.
  const Eigen::Matrix3d r_m = m_from.RotationMatrix();
  const Eigen::Matrix3d lever = Skew(r.motion.rotation * m_to.translation);
  Matrix6d j = Matrix6d::Zero();
  j.topLeftCorner<3, 3>() = r_m.transpose();
  j.bottomLeftCorner<3, 3>() = -r_m.transpose() * lever;
  j.bottomRightCorner<3, 3>() = r_m.transpose();
  m->covariance = RotateCovariance(j * r.covariance * j.transpose(), rect_from_left_);
  m->inliers = r.votes;
  m->ok = true;
}

// The edge from pair i-1 to pair i with its counts; its status and motion
// are set by the caller.
OdometryEdge OdometryRun::NewEdge(size_t i, const MotionEstimate& m) const {
  OdometryEdge e;
  e.from = static_cast<int>(i - 1);
  e.to = static_cast<int>(i);
  e.time_from_s = input_.pairs[i - 1].time_s;
  e.time_to_s = input_.pairs[i].time_s;
  e.method = method_;
  e.features = static_cast<int>(current_.features.size());
  e.matches = static_cast<int>(correspondences_.size());
  e.inliers = m.inliers;
  return e;
}

// Pair i joins the window at the pose of its edge's motion `m`: the inlier
// tracks continue their window segments (or start one).
void OdometryRun::ContinueWindowSegments(size_t i, const MotionEstimate& m) {
  window_pose_[i] = window_pose_[i - 1] * m.to_in_from;
  std::vector<odometry::WindowObservation> seen;
  std::unordered_map<int64_t, int64_t> segment_now;
  for (int k : m.inlier_index) {
    const odometry::StereoFeature& a = previous_.features[matches_[k].from];
    const odometry::StereoFeature& b = current_.features[matches_[k].to];
    auto it = segment_of_.find(a.track);
    int64_t segment = 0;
    if (it != segment_of_.end()) {
      segment = it->second;
    } else {
      segment = next_segment_++;
      seen.push_back({segment, static_cast<int>(i - 1), {a.left.x(), a.left.y(), a.right_u}});
    }
    seen.push_back({segment, static_cast<int>(i), {b.left.x(), b.left.y(), b.right_u}});
    segment_now[b.track] = segment;
  }
  segment_of_ = std::move(segment_now);
  window_.Add(static_cast<int>(i), window_pose_[i], seen);
}

// The stage's phases in order; the summary of the run.
OdometrySummary OdometryRun::Run() {
  TrackPairs();
  EdgesToCameraFrames();
  const std::vector<TrajectoryRow> rows = Trajectory();
  const FeatureTracks tracks = KeepTracks(observations_);
  SummariseEdges();
  WriteOutputs(rows, tracks);
  LogSummary();
  return summary_;
}

}  // namespace odometry

using odometry::OdometryRun;

OdometrySummary RunOdometry(const OdometryOptions& options, const Workspace& workspace) {
  StartStage("odometry", options);
  OdometryRun run(options, workspace);
  return run.Run();
}

}  // namespace seamap
