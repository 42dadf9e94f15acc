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
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/progress.h"
#include "seamap/core/timer.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

namespace {

bool CheckDisparities(const OdometryOptions& o, std::string* why) {
  if (o.max_disparity_px > o.min_disparity_px) return true;
  *why = "max_disparity_px: expected > min_disparity_px (" + FormatOptionNumber(o.min_disparity_px, false) +
         "), found " + FormatOptionNumber(o.max_disparity_px, false);
  return false;
}

}  // namespace

const OptionTable& OdometryOptions::Table() {
  static const OptionTable table = OptionTable("odometry", "stereo odometry of consecutive pairs (after ingest)", {
      {"features", &OdometryOptions::features, "", Choices{"klt", "orb", "sift"}, "klt",
       "feature front end: klt (FAST corners tracked by KLT), orb or sift (descriptor matching)"},
      {"rescue_features", &OdometryOptions::rescue_features, "", Choices{"sift", "orb", "none"}, "orb",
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
      {"max_features", &OdometryOptions::max_features, "", Range::AtLeast(20), 1200, "features per image"},
      {"bucket_px", &OdometryOptions::bucket_px, "px", Range::AtLeast(8), 48, "bucketing cell size"},
      {"per_bucket", &OdometryOptions::per_bucket, "", Range::AtLeast(1), 4, "features kept per bucketing cell"},
      {"fast_threshold", &OdometryOptions::fast_threshold, "grey levels", Range::Closed(1, 255), 15,
       "FAST corner threshold"},
      {"min_disparity_px", &OdometryOptions::min_disparity_px, "px", Range::Above(0), 0.5,
       "smallest stereo disparity accepted"},
      {"max_disparity_px", &OdometryOptions::max_disparity_px, "px", Range::Above(0), 256,
       "largest stereo disparity accepted, above min_disparity_px"},
      {"sigma_px", &OdometryOptions::sigma_px, "px", Range::Above(0), 0.5, "1-sigma of a feature position"},
      {"disparity_offset_px", &OdometryOptions::disparity_offset_px, "px", Range(), 0.0,
       "added to every measured disparity (a known rectification bias)"},
      {"estimate_disparity_offset", &OdometryOptions::estimate_disparity_offset, "", Range(), true,
       "reprojection objective: estimate the stereo pair's disparity offset with each motion and apply the "
       "running estimate to later triangulations"},
      {"window_size", &OdometryOptions::window_size, "", Range::AtLeast(2), 6,
       "pairs in the sliding-window bundle adjustment (2: the two-pair estimates only)"},
      {"window_max_points", &OdometryOptions::window_max_points, "", Range::AtLeast(10), 1000,
       "points in the sliding-window adjustment at most"},
      {"window_offset_sigma_px", &OdometryOptions::window_offset_sigma_px, "px", Range::Above(0), 0.05,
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

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct Pair {
  cv::Mat left, right;
  std::vector<cv::Mat> ring;  // the camera ring's images (multicam)
  double decode_s = 0;
};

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

}  // namespace

OdometrySummary RunOdometry(const OdometryOptions& options, const Workspace& workspace) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
  LogStageHeading("odometry");
  Timer timer;
  const IngestFiles ingest = workspace.Ingest();
  const std::vector<ImagePair> pairs = ReadImageList(ingest.Images().string());
  const RigFile rig = ReadRigFile(ingest.Rig().string());
  const std::vector<PosePrior> priors = ReadPosePriors(ingest.PosePriors().string());
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  if (pairs.size() < 2) throw InputError(ingest.Images().string(), 0, "odometry needs at least 2 image pairs");
  if (priors.size() != pairs.size()) {
    throw InputError(ingest.PosePriors().string(), 0,
                     fmt::format("{} priors for {} pairs in {}", priors.size(), pairs.size(), ingest.Images().string()));
  }

  odometry::FrontEndOptions fo;
  fo.features = options.features;
  fo.rescue_features = options.rescue_features;
  fo.max_features = options.max_features;
  fo.bucket_px = options.bucket_px;
  fo.per_bucket = options.per_bucket;
  fo.fast_threshold = options.fast_threshold;
  fo.min_disparity_px = options.min_disparity_px;
  fo.max_disparity_px = options.max_disparity_px;
  fo.sigma_px = options.sigma_px;
  fo.disparity_offset_px = options.disparity_offset_px;
  odometry::FrontEnd front(rig.stereo, fo);
  const StereoRectification& rect = front.rectification();
  RectifiedCamera camera{rect.rectified.fx, rect.rectified.fy, rect.rectified.cx, rect.rectified.cy,
                                   rect.baseline_m};
  // multicam: the stereo pair's two-pair estimate gives the ring's scale.
  const bool multicam = options.objective == "multicam";
  // The sliding-window adjustment estimates the disparity offset itself; the
  // two-pair estimates then take the window's.
  const bool windowed = options.window_size > 2;
  MotionOptions mo;
  mo.objective = multicam ? "reprojection" : options.objective;
  mo.loss = options.loss;
  mo.loss_scale = options.loss_scale;
  mo.sigma_px = options.sigma_px;
  mo.ransac_iterations = options.ransac_iterations;
  mo.inlier_chi2 = options.inlier_chi2;
  mo.min_inliers = options.min_inliers;
  mo.estimate_offset = options.estimate_disparity_offset && !windowed;
  std::vector<RingCamera> ring;
  std::vector<RingFrame> ring_frames;
  if (multicam) {
    ring = ReadCameraRingYaml(ingest.Ring().string());
    ring_frames = ReadRingImageList(ingest.RingImages().string());
    if (ring.empty()) {
      throw InputError(ingest.Ring().string(), 0,
                       "objective multicam needs a camera ring (camera_ring in the mission); this survey has none");
    }
    if (ring_frames.size() != pairs.size()) {
      throw InputError(ingest.RingImages().string(), 0,
                       fmt::format("{} ring rows for {} pairs", ring_frames.size(), pairs.size()));
    }
  }
  odometry::MultiCameraOptions mco;
  mco.sigma_px = options.sigma_px;
  mco.min_inliers = options.min_inliers;
  odometry::MultiCameraVo ring_vo(ring, mco);
  const Eigen::Matrix3d rect_from_left = rect.rect_left_from_left.RotationMatrix();
  const std::string method = options.features + "+" + options.objective + (options.window_size > 2 ? "+window" : "");
  std::mt19937 rng(12345);
  double offset_mean = options.disparity_offset_px, offset_info = 0.0, offset_sum = 0.0;
  odometry::WindowOptions wo;
  wo.size = options.window_size;
  wo.max_points = options.window_max_points;
  wo.offset_sigma_px = options.window_offset_sigma_px;
  wo.sigma_px = options.sigma_px;
  wo.loss = options.loss;
  wo.loss_scale = options.loss_scale;
  wo.estimate_offset = options.estimate_disparity_offset;  // the window is a reprojection adjustment whatever the two-pair objective
  odometry::SlidingWindow window(camera, wo);
  odometry::SpbmOptions so;
  so.inlier_chi2 = options.inlier_chi2;
  so.min_inliers = options.min_inliers;
  so.ransac_iterations = options.ransac_iterations;
  odometry::Spbm spbm(camera, options.sigma_px, so);
  std::vector<Rigid3> window_pose(pairs.size());  // rectified left camera in the window's world
  std::unordered_map<int64_t, int64_t> segment_of;  // front-end track of the previous pair -> window segment
  int64_t next_segment = 0;

  OdometrySummary summary;
  summary.num_pairs = static_cast<int>(pairs.size());
  // Edges in the rectified left frames while the loop runs.
  std::vector<OdometryEdge> edges;
  std::vector<TrackObservation> observations;
  odometry::Frame previous, current;
  std::vector<odometry::Match> matches;
  Progress progress("odometry pairs", static_cast<int64_t>(pairs.size()));
  auto ring_images = [&](size_t i) { return multicam ? ring_frames[i].images : std::vector<std::string>{}; };
  std::future<Pair> next = std::async(std::launch::async, Load, pairs[0], ring_images(0));
  auto mount = [&](size_t i) { return pairs[i].VehicleFromCamera(rig.vehicle_from_camera); };
  // A feature's observation in pair i, in the raw images, for the tracks file.
  auto observe = [&](const odometry::StereoFeature& f, size_t i) {
    const Eigen::Vector2d l = front.RawLeft(f.left), r = front.RawRight({f.right_u, f.left.y()});
    observations.push_back({f.track, static_cast<int>(i), l.x(), l.y(), r.x(), r.y()});
  };
  // Whether the navigation prior's motion from pair i-1 to pair i is there and used.
  auto navigated = [&](size_t i) { return options.use_navigation && priors[i - 1].has_prior && priors[i].has_prior; };
  // The navigation prior's motion from pair i-1 to pair i (left camera frames).
  auto prior_motion = [&](size_t i) {
    return (priors[i - 1].WorldFromVehicle() * mount(i - 1)).Inverse() * (priors[i].WorldFromVehicle() * mount(i));
  };
  const Rigid3 s_rect(rect.rect_left_from_left.rotation, Eigen::Vector3d::Zero());
  // After a failed or inconsistent edge the window restarts at pair i: the
  // two pairs are not connected.
  auto restart_window = [&](size_t i) {
    spbm.Reset();
    window.Reset();
    segment_of.clear();
    window_pose[i] = Rigid3::Identity();
    window.Add(static_cast<int>(i), window_pose[i], {});
  };
  // The covariance of the navigation prior's motion between two pairs, as
  // the options model it.
  auto prior_covariance = [&](const Rigid3& prior) {
    const double st = options.nav_sigma_m + options.nav_sigma_fraction * prior.translation.norm();
    Matrix6d c = Matrix6d::Zero();
    c.diagonal() << Eigen::Vector3d::Constant(options.nav_sigma_rad * options.nav_sigma_rad),
        Eigen::Vector3d::Constant(st * st);
    return c;
  };
  // The chi-square of a motion (rectified frames) against the navigation
  // prior's; false (the edge flagged inconsistent) above the gate.
  auto ConsistentWithNavigation = [&](const MotionEstimate& m, size_t i, OdometryEdge* e) {
    if (!navigated(i)) return true;
    const Rigid3 motion = s_rect.Inverse() * m.to_in_from * s_rect;
    const Matrix6d covariance = RotateCovariance(m.covariance, rect_from_left.transpose());
    const Rigid3 prior = prior_motion(i);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = RotationVector(motion.rotation * prior.rotation.inverse());
    d.tail<3>() = motion.translation - prior.translation;
    e->nav_chi2 = d.dot((prior_covariance(prior) + covariance).ldlt().solve(d));
    if (e->nav_chi2 <= options.nav_gate_chi2) return true;
    e->status = EdgeStatus::kInconsistent;
    e->reason = fmt::format("disagrees with the navigation prior (chi-square {:.1f} > {:.1f})", e->nav_chi2,
                            options.nav_gate_chi2);
    e->to_in_from = m.to_in_from;
    e->covariance = m.covariance;
    return false;
  };
  // The window's adjustment after pair i runs while pair i+1 is tracked
  // (its offset reaches the front end one pair later); the result is applied
  // before pair i+1 joins the window.
  struct Adjusted {
    bool ok = false;
    double offset = 0, variance = 0, seconds = 0;
  };
  std::future<Adjusted> adjusting;
  auto apply_window = [&]() {
    if (!adjusting.valid()) return;
    const Adjusted r = adjusting.get();
    summary.window_s += r.seconds;
    if (!r.ok) return;
    offset_mean = r.offset;
    if (r.variance > 0) offset_info = 1.0 / r.variance;
    // Every edge inside the window takes the adjusted motion.
    const std::vector<int> frames = window.Frames();
    for (int f : frames) window_pose[static_cast<size_t>(f)] = window.Pose(f);
    for (size_t k = 1; k < frames.size(); ++k) {
      edges[static_cast<size_t>(frames[k] - 1)].to_in_from =
          window_pose[static_cast<size_t>(frames[k - 1])].Inverse() * window_pose[static_cast<size_t>(frames[k])];
    }
    if (wo.estimate_offset) front.SetDisparityOffset(offset_mean);
  };
  for (size_t i = 0; i < pairs.size(); ++i) {
    Pair images = next.get();
    if (i + 1 < pairs.size()) next = std::async(std::launch::async, Load, pairs[i + 1], ring_images(i + 1));
    summary.decode_s += images.decode_s;
    if (images.left.cols != rig.stereo.left.width || images.left.rows != rig.stereo.left.height) {
      throw InputError(pairs[i].left, 0, fmt::format("image is {}x{}, the calibration says {}x{}", images.left.cols,
                                                     images.left.rows, rig.stereo.left.width, rig.stereo.left.height));
    }
    // Motion prior for the tracker (rectified frames): the navigation's, else
    // the previous edge's (constant velocity).
    std::optional<Rigid3> predicted;
    if (i > 0 && navigated(i)) {
      predicted = s_rect * prior_motion(i) * s_rect.Inverse();
    } else if (i > 1 && edges.back().status == EdgeStatus::kOk) {
      predicted = edges.back().to_in_from;
    }
    Timer t_front;
    front.Process(images.left, images.right, i > 0 ? &previous : nullptr, predicted ? &*predicted : nullptr, &current,
                  &matches);
    summary.frontend_s += t_front.ElapsedSeconds();
    for (const odometry::StereoFeature& f : current.features) observe(f, i);
    if (i == 0) restart_window(0);  // the first window starts here
    if (i == 0 && multicam) ring_vo.Process(images.ring, 0.0, 0.0);  // detects only
    if (i > 0) {
      Timer t_motion;
      // The two-pair motion from matched features of two frames.
      std::vector<Correspondence> c;
      auto estimate = [&](const odometry::Frame& from, const odometry::Frame& to,
                          const std::vector<odometry::Match>& found) {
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
        mo.offset_px = offset_mean;
        if (options.objective == "spbm") {
          std::vector<int64_t> tracks;
          for (const odometry::Match& k : found) tracks.push_back(to.features[k.to].track);
          std::optional<Rigid3> nav;
          Matrix6d nav_covariance;
          if (navigated(i)) {
            const Rigid3 p = prior_motion(i);
            nav = s_rect * p * s_rect.Inverse();
            nav_covariance = RotateCovariance(prior_covariance(p), rect_from_left);
          }
          return spbm.Estimate(c, tracks, nav ? &*nav : nullptr, nav ? &nav_covariance : nullptr, &rng);
        }
        return EstimateMotion(c, camera, mo, &rng);
      };
      MotionEstimate m = estimate(previous, current, matches);
      double rescue_s = 0;  // counted with the front end
      // A failed or weak edge (few inliers for the features there were to
      // track: a fast turn the prediction missed) is tried again: both frames
      // matched from scratch with rotation-invariant descriptors give a
      // coarse motion, and the features are tracked again from it (into the
      // current image with the rotation taken out). The edge with the most
      // inliers of the two trackings is kept (the descriptors' own motion
      // only when both failed: descriptor keypoints are less precise).
      const bool weak = !m.ok || m.inliers < options.rescue_below_fraction * static_cast<double>(previous.features.size());
      if (weak && !multicam && options.features == "klt" && options.rescue_features != "none") {
        const Timer t_rescue;
        const bool first_ok = m.ok;
        const std::string first_reason = m.ok ? fmt::format("{} inliers", m.inliers) : m.reason;
        odometry::Frame previous_described, current_described;
        std::vector<odometry::Match> described;
        front.Rescue(previous, current, &previous_described, &current_described, &described);
        ++summary.rescued;
        const MotionEstimate coarse = estimate(previous_described, current_described, described);
        std::string outcome = coarse.ok ? fmt::format("{} inliers", coarse.inliers) : coarse.reason;
        if (coarse.ok) {
          const MotionEstimate first = m;
          const std::vector<odometry::StereoFeature> first_features = current.features;
          const std::vector<odometry::Match> first_matches = matches;
          front.Track(&previous, &coarse.to_in_from, &current, &matches);
          const MotionEstimate again = estimate(previous, current, matches);
          // The current pair's observations give way to the kept features'.
          while (!observations.empty() && observations.back().pair == static_cast<int>(i)) observations.pop_back();
          if (again.ok && (!first.ok || again.inliers >= first.inliers)) {
            m = again;
            outcome += fmt::format("; tracked again from it: {} inliers (kept)", again.inliers);
          } else if (first.ok) {
            m = first;
            current.features = first_features;
            matches = first_matches;
            outcome += fmt::format("; tracked again from it: {}; the first tracking kept",
                                   again.ok ? fmt::format("{} inliers", again.inliers) : again.reason);
          } else {
            // The edge is the descriptors'; so are the two pairs' features
            // (the previous pair's join its tracks).
            m = coarse;
            previous.features = previous_described.features;
            current = current_described;
            matches = described;
            for (const odometry::Match& k : matches) observe(previous.features[k.from], i - 1);
            outcome += fmt::format("; tracked again from it: {}; the descriptors' motion kept", again.reason);
          }
          for (const odometry::StereoFeature& f : current.features) observe(f, i);
        }
        spdlog::info("pairs {} -> {}: tracking {} ({}); descriptor matching: {}", i - 1, i,
                     first_ok ? "weak" : "failed", first_reason, outcome);
        rescue_s = t_rescue.ElapsedSeconds();
        summary.frontend_s += rescue_s;
      }
      if (multicam) {
        // The ring's motion, scaled by the stereo pair's step (else the navigation's).
        const Rigid3 m_from = mount(i - 1), m_to = mount(i);
        double length = 0, length_sigma = 0;
        if (m.ok) {
          const Rigid3 vehicle = m_from * (s_rect.Inverse() * m.to_in_from * s_rect) * m_to.Inverse();
          length = vehicle.translation.norm();
          // The step's direction in the rectified frame, where the covariance is.
          const Eigen::Vector3d d = rect_from_left * (m_from.rotation.inverse() * vehicle.translation.normalized());
          length_sigma = std::sqrt(std::max(1e-12, d.dot(m.covariance.bottomRightCorner<3, 3>() * d)));
        } else if (navigated(i)) {
          length = (m_from * prior_motion(i) * m_to.Inverse()).translation.norm();
          length_sigma = options.nav_sigma_m + options.nav_sigma_fraction * length;
        }
        // The tracking's seed: the stereo motion (else the navigation's), the
        // seafloor at the altitude (else at the stereo points' median depth).
        std::optional<Rigid3> seed;
        if (m.ok) {
          seed = m_from * (s_rect.Inverse() * m.to_in_from * s_rect) * m_to.Inverse();
        } else if (navigated(i)) {
          seed = m_from * prior_motion(i) * m_to.Inverse();
        }
        double ground = std::isfinite(priors[i - 1].altitude_m) ? priors[i - 1].altitude_m : 0.0;
        if (!(ground > 0) && !previous.features.empty()) {
          std::vector<double> z;
          for (const odometry::StereoFeature& f : previous.features) z.push_back(f.point.point.z());
          std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
          ground = z[z.size() / 2] + m_from.translation.z();
        }
        const odometry::MultiCameraResult r =
            ring_vo.Process(images.ring, length, length_sigma, seed ? &*seed : nullptr, ground);
        if (r.ok) {
          const Rigid3 left = m_from.Inverse() * r.motion * m_to;
          m.to_in_from = s_rect * left * s_rect.Inverse();
          // Covariance from the vehicle frame to the left camera's (rotation
          // left-perturbed, translation additive), then to the rectified frame.
          const Eigen::Matrix3d r_m = m_from.RotationMatrix();
          const Eigen::Matrix3d lever = Skew(r.motion.rotation * m_to.translation);
          Matrix6d j = Matrix6d::Zero();
          j.topLeftCorner<3, 3>() = r_m.transpose();
          j.bottomLeftCorner<3, 3>() = -r_m.transpose() * lever;
          j.bottomRightCorner<3, 3>() = r_m.transpose();
          m.covariance = RotateCovariance(j * r.covariance * j.transpose(), rect_from_left);
          m.inliers = r.votes;
          m.ok = true;
        } else {
          m.ok = false;
          m.reason = "camera ring: " + r.reason;
        }
      }
      if (m.ok && !windowed && options.objective == "reprojection" && options.estimate_disparity_offset &&
          m.offset_variance > 0) {
        // Information-weighted running mean of the per-edge estimates.
        offset_info += 1.0 / m.offset_variance;
        offset_sum += m.offset_px / m.offset_variance;
        offset_mean = offset_sum / offset_info;
        front.SetDisparityOffset(offset_mean);
      }
      OdometryEdge e;
      e.from = static_cast<int>(i - 1);
      e.to = static_cast<int>(i);
      e.time_from_s = pairs[i - 1].time_s;
      e.time_to_s = pairs[i].time_s;
      e.method = method;
      e.features = static_cast<int>(current.features.size());
      e.matches = static_cast<int>(c.size());
      e.inliers = m.inliers;
      apply_window();
      if (!m.ok) {
        e.status = EdgeStatus::kFailed;
        e.reason = m.reason;
        spdlog::warn("pairs {} -> {}: odometry failed: {}", i - 1, i, m.reason);
        restart_window(i);
      } else if (!ConsistentWithNavigation(m, i, &e)) {
        spdlog::warn("pairs {} -> {}: {}", i - 1, i, e.reason);
        restart_window(i);
      } else {
        e.to_in_from = m.to_in_from;
        e.covariance = m.covariance;
        // The inlier tracks continue their window segments (or start one).
        window_pose[i] = window_pose[i - 1] * m.to_in_from;
        std::vector<odometry::WindowObservation> seen;
        std::unordered_map<int64_t, int64_t> segment_now;
        for (int k : m.inlier_index) {
          const odometry::StereoFeature& a = previous.features[matches[k].from];
          const odometry::StereoFeature& b = current.features[matches[k].to];
          auto it = segment_of.find(a.track);
          int64_t segment = 0;
          if (it != segment_of.end()) {
            segment = it->second;
          } else {
            segment = next_segment++;
            seen.push_back({segment, static_cast<int>(i - 1), {a.left.x(), a.left.y(), a.right_u}});
          }
          seen.push_back({segment, static_cast<int>(i), {b.left.x(), b.left.y(), b.right_u}});
          segment_now[b.track] = segment;
        }
        segment_of = std::move(segment_now);
        window.Add(static_cast<int>(i), window_pose[i], seen);
      }
      edges.push_back(e);
      if (windowed && e.status == EdgeStatus::kOk) {
        const bool last = i + 1 == pairs.size();
        const double prior = offset_mean;
        adjusting = std::async(std::launch::async, [&window, prior, last]() {
          Adjusted r;
          Timer t;
          r.offset = prior;
          r.ok = window.Optimize(&r.offset, last ? &r.variance : nullptr);
          r.seconds = t.ElapsedSeconds();
          return r;
        });
      }
      summary.motion_s += t_motion.ElapsedSeconds() - rescue_s;
    }
    std::swap(previous, current);
    progress.Tick();
  }
  apply_window();
  progress.Finish();
  // From the rectified left frames to the left camera frames.
  for (OdometryEdge& e : edges) {
    if (e.status == EdgeStatus::kFailed) continue;
    e.to_in_from = s_rect.Inverse() * e.to_in_from * s_rect;
    e.covariance = RotateCovariance(e.covariance, rect_from_left.transpose());
  }

  // Odometry-only trajectory: anchored at the first prior pose (or the first
  // camera); failed and inconsistent steps take the navigation prior's motion
  // (or, without navigation, the previous step's). With navigation, the
  // sigmas grow from the first prior's by first-order propagation of the
  // edge covariances (the prior's modelled one for bridged steps); the
  // state is the camera's world-frame rotation (left perturbation) and
  // position.
  std::vector<TrajectoryRow> rows(pairs.size());
  std::unique_ptr<LocalNedFrame> frame;
  if (info.georeferenced) frame = std::make_unique<LocalNedFrame>(info.origin);
  Rigid3 world_from_camera = priors[0].has_prior ? priors[0].WorldFromVehicle() * mount(0) : Rigid3::Identity();
  Rigid3 last_step = Rigid3::Identity();
  Matrix6d sigma = Matrix6d::Zero();
  if (priors[0].has_prior) {
    // From (north, east, depth, roll, pitch, heading) of the vehicle to the camera's state.
    const Rigid3 vehicle = priors[0].WorldFromVehicle();
    const Eigen::Matrix3d a = WorldRotationFromEulerRates(priors[0].rpy_rad);
    Matrix6d k = Matrix6d::Zero();
    k.topRightCorner<3, 3>() = a;
    k.bottomLeftCorner<3, 3>() = Eigen::Matrix3d::Identity();
    k.bottomRightCorner<3, 3>() = -Skew(vehicle.RotationMatrix() * mount(0).translation) * a;
    sigma = k * priors[0].covariance * k.transpose();
  }
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (i > 0) {
      const OdometryEdge& e = edges[i - 1];
      Rigid3 step = e.to_in_from;
      Matrix6d step_covariance = e.covariance;
      if (e.status != EdgeStatus::kOk) {
        step = navigated(i) ? prior_motion(i) : last_step;
        step_covariance = prior_covariance(step);
      }
      const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
      Matrix6d f = Matrix6d::Identity(), g = Matrix6d::Zero();
      f.bottomLeftCorner<3, 3>() = -Skew(r * step.translation);
      g.topLeftCorner<3, 3>() = r;
      g.bottomRightCorner<3, 3>() = r;
      sigma = f * sigma * f.transpose() + g * step_covariance * g.transpose();
      last_step = step;
      world_from_camera = world_from_camera * step;
    }
    TrajectoryRow& r = rows[i];
    r.time_s = pairs[i].time_s;
    r.left = fs::path(pairs[i].left).filename().string();
    r.has_camera = true;
    r.world_from_camera = world_from_camera;
    if (priors[0].has_prior) {
      const Rigid3 vehicle = world_from_camera * mount(i).Inverse();
      r.has_vehicle = true;
      r.position_ned_m = vehicle.translation;
      r.rpy_rad = RollPitchHeadingFromRotation(vehicle.RotationMatrix());
      if (frame) {
        const GeodeticPoint g = frame->ToGeodetic({vehicle.translation.x(), vehicle.translation.y(), 0.0});
        r.has_geodetic = true;
        r.latitude_deg = g.latitude_deg;
        r.longitude_deg = g.longitude_deg;
      }
      // The vehicle's position moves with the camera's rotation through the lever arm.
      Matrix6d j = Matrix6d::Zero();
      j.topLeftCorner<3, 3>() = -Skew(vehicle.translation - world_from_camera.translation);
      j.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity();
      j.bottomLeftCorner<3, 3>() = Eigen::Matrix3d::Identity();
      Matrix6d c = j * sigma * j.transpose();  // (position, rotation), world frame
      const Eigen::Matrix3d a_inverse = WorldRotationFromEulerRates(r.rpy_rad).inverse();
      c.bottomRightCorner<3, 3>() = a_inverse * c.bottomRightCorner<3, 3>() * a_inverse.transpose();
      r.sigma = c.diagonal().cwiseSqrt();
    }
  }
  // Tracks: only features seen in two pairs or more.
  std::map<int64_t, int> length;
  for (const TrackObservation& o : observations) ++length[o.track];
  std::vector<TrackObservation> kept;
  for (const TrackObservation& o : observations) {
    if (length[o.track] >= 2) kept.push_back(o);
  }
  // In pair order (a rescued pair adds observations to the pair before it).
  std::stable_sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.pair < b.pair; });

  double inliers = 0;
  for (const OdometryEdge& e : edges) {
    if (e.status == EdgeStatus::kOk) ++summary.num_ok;
    if (e.status == EdgeStatus::kFailed) ++summary.num_failed;
    if (e.status == EdgeStatus::kInconsistent) ++summary.num_inconsistent;
    inliers += e.inliers;
  }
  summary.mean_inliers = inliers / edges.size();
  summary.disparity_offset_px = offset_mean;
  summary.disparity_offset_sigma_px = offset_info > 0 ? 1.0 / std::sqrt(offset_info) : 0.0;

  workspace.CreateDirectories();
  const OdometryFiles odo = workspace.Odometry();
  StagingDir staging(odo.dir);
  const OdometryFiles files{staging.path()};
  WriteOdometryEdges(edges, files.Edges().string());
  WriteFeatureTracks(kept, files.Tracks().string());
  AtomicFile product(workspace.Products().TrajectoryOdometry());
  WriteTrajectoryCsv(rows, product.temp_path().string());
  summary.wall_time_s = timer.ElapsedSeconds();
  StageManifest manifest;
  manifest.stage = "odometry";
  manifest.inputs = workspace.OdometryInputs();
  manifest.outputs = workspace.OdometryOutputs();
  manifest.options = OdometryOptions::Table().Values(options);
  manifest.summary = {{"pairs", summary.num_pairs},
                      {"edges_ok", summary.num_ok},
                      {"edges_failed", summary.num_failed},
                      {"edges_inconsistent", summary.num_inconsistent},
                      {"pairs_rescued", summary.rescued},
                      {"mean_inliers", summary.mean_inliers},
                      {"disparity_offset_px", summary.disparity_offset_px},
                      {"disparity_offset_sigma_px", summary.disparity_offset_sigma_px},
                      {"tracks", length.size()},
                      {"track_observations", kept.size()},
                      {"method", method},
                      {"odometry_edges_format_version", kOdometryEdgesFormatVersion},
                      {"feature_tracks_format_version", kFeatureTracksFormatVersion}};
  manifest.wall_time_s = summary.wall_time_s;
  WriteStageManifest(manifest, files.Manifest());
  staging.Commit();
  product.Commit();
  spdlog::info("{} pairs: {} edges ok, {} failed, {} inconsistent ({} rescued by descriptors); {:.0f} inliers per edge; disparity offset "
               "{:.3f} ± {:.3f} px; {:.1f} pairs/s (decode {:.2f} s, front end {:.2f} s, motion {:.2f} s, window {:.2f} s)",
               summary.num_pairs, summary.num_ok, summary.num_failed, summary.num_inconsistent, summary.rescued,
               summary.mean_inliers,
               summary.disparity_offset_px, summary.disparity_offset_sigma_px,
               summary.num_pairs / summary.wall_time_s, summary.decode_s, summary.frontend_s, summary.motion_s,
               summary.window_s);
  return summary;
}

}  // namespace seamap
