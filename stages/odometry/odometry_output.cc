#include "odometry_output.h"

#include <cmath>
#include <memory>

#include <Eigen/Geometry>

#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/formats/manifest.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/rotation.h"

namespace seamap::odometry {

// From the rectified left frames to the left camera frames.
void OdometryRun::EdgesToCameraFrames() {
  for (OdometryEdge& e : edges_) {
    if (e.status == EdgeStatus::kFailed) continue;
    e.to_in_from = s_rect_.Inverse() * e.to_in_from * s_rect_;
    e.covariance = RotateCovariance(e.covariance, rect_from_left_.transpose());
  }
}

// Odometry-only trajectory: anchored at the first prior pose (or the first
// camera); failed and inconsistent steps take the navigation prior's motion
// (or, without navigation, the previous step's). With navigation, the
// sigmas grow from the first prior's by first-order propagation of the
// edge covariances (the prior's modelled one for bridged steps); the
// state is the camera's world-frame rotation (left perturbation) and
// position.
std::vector<TrajectoryRow> OdometryRun::Trajectory() const {
  const std::vector<ImagePair>& pairs = input_.pairs;
  const std::vector<PosePrior>& priors = input_.priors;
  std::vector<TrajectoryRow> rows(pairs.size());
  std::unique_ptr<LocalNedFrame> frame;
  if (input_.info.georeferenced) frame = std::make_unique<LocalNedFrame>(input_.info.origin);
  Rigid3 world_from_camera = priors[0].has_prior ? priors[0].WorldFromVehicle() * Mount(0) : Rigid3::Identity();
  Rigid3 last_step = Rigid3::Identity();
  Matrix6d sigma = Matrix6d::Zero();
  if (priors[0].has_prior) {
    // From (north, east, depth, roll, pitch, heading) of the vehicle to the camera's state.
    const Rigid3 vehicle = priors[0].WorldFromVehicle();
    const Eigen::Matrix3d a = WorldRotationFromEulerRates(priors[0].rpy_rad);
    Matrix6d k = Matrix6d::Zero();
    k.topRightCorner<3, 3>() = a;
    k.bottomLeftCorner<3, 3>() = Eigen::Matrix3d::Identity();
    k.bottomRightCorner<3, 3>() = -Skew(vehicle.RotationMatrix() * Mount(0).translation) * a;
    sigma = k * priors[0].covariance * k.transpose();
  }
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (i > 0) {
      const OdometryEdge& e = edges_[i - 1];
      Rigid3 step = e.to_in_from;
      Matrix6d step_covariance = e.covariance;
      if (e.status != EdgeStatus::kOk) {
        step = Navigated(i) ? PriorMotion(i) : last_step;
        step_covariance = PriorCovariance(step);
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
    if (priors[0].has_prior) SetVehicle(i, world_from_camera, sigma, frame.get(), &r);
  }
  return rows;
}

// Row i's vehicle pose (and geodetic position when `frame` is given) and
// sigmas, from its camera's pose and the camera state's covariance `sigma`.
void OdometryRun::SetVehicle(size_t i, const Rigid3& world_from_camera, const Matrix6d& sigma,
                             const LocalNedFrame* frame, TrajectoryRow* r) const {
  const Rigid3 vehicle = world_from_camera * Mount(i).Inverse();
  r->has_vehicle = true;
  r->position_ned_m = vehicle.translation;
  r->rpy_rad = RollPitchHeadingFromRotation(vehicle.RotationMatrix());
  if (frame) {
    const GeodeticPoint g = frame->ToGeodetic({vehicle.translation.x(), vehicle.translation.y(), 0.0});
    r->has_geodetic = true;
    r->latitude_deg = g.latitude_deg;
    r->longitude_deg = g.longitude_deg;
  }
  // The vehicle's position moves with the camera's rotation through the lever arm.
  Matrix6d j = Matrix6d::Zero();
  j.topLeftCorner<3, 3>() = -Skew(vehicle.translation - world_from_camera.translation);
  j.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity();
  j.bottomLeftCorner<3, 3>() = Eigen::Matrix3d::Identity();
  Matrix6d c = j * sigma * j.transpose();  // (position, rotation), world frame
  const Eigen::Matrix3d a_inverse = WorldRotationFromEulerRates(r->rpy_rad).inverse();
  c.bottomRightCorner<3, 3>() = a_inverse * c.bottomRightCorner<3, 3>() * a_inverse.transpose();
  r->sigma = c.diagonal().cwiseSqrt();
}

// The summary's edge counts, mean inliers and final disparity offset.
void OdometryRun::SummariseEdges() {
  double inliers = 0;
  for (const OdometryEdge& e : edges_) {
    if (e.status == EdgeStatus::kOk) ++summary_.num_ok;
    if (e.status == EdgeStatus::kFailed) ++summary_.num_failed;
    if (e.status == EdgeStatus::kInconsistent) ++summary_.num_inconsistent;
    inliers += e.inliers;
  }
  summary_.mean_inliers = inliers / edges_.size();
  summary_.disparity_offset_px = offset_mean_;
  summary_.disparity_offset_sigma_px = offset_info_ > 0 ? 1.0 / std::sqrt(offset_info_) : 0.0;
}

// Writes the edges, the tracks, the odometry-only trajectory and the
// manifest (staged, then committed); sets the summary's wall time.
void OdometryRun::WriteOutputs(const std::vector<TrajectoryRow>& rows, const FeatureTracks& tracks) {
  workspace_.CreateDirectories();
  const OdometryFiles odo = workspace_.Odometry();
  StagingDir staging(odo.dir);
  const OdometryFiles files{staging.path()};
  WriteOdometryEdges(edges_, files.Edges().string());
  WriteFeatureTracks(tracks.kept, files.Tracks().string());
  AtomicFile product(workspace_.Products().TrajectoryOdometry());
  WriteTrajectoryCsv(rows, product.temp_path().string());
  summary_.wall_time_s = timer_.ElapsedSeconds();
  StageManifest manifest("odometry", workspace_.OdometryInputs(), workspace_.OdometryOutputs(),
                         OdometryOptions::Table().Values(options_));
  manifest.summary = {{"pairs", summary_.num_pairs},
                      {"edges_ok", summary_.num_ok},
                      {"edges_failed", summary_.num_failed},
                      {"edges_inconsistent", summary_.num_inconsistent},
                      {"pairs_rescued", summary_.rescued},
                      {"mean_inliers", summary_.mean_inliers},
                      {"disparity_offset_px", summary_.disparity_offset_px},
                      {"disparity_offset_sigma_px", summary_.disparity_offset_sigma_px},
                      {"tracks", tracks.num_tracks},
                      {"track_observations", tracks.kept.size()},
                      {"method", method_},
                      {"odometry_edges_format_version", kOdometryEdgesFormatVersion},
                      {"feature_tracks_format_version", kFeatureTracksFormatVersion}};
  manifest.wall_time_s = summary_.wall_time_s;
  WriteStageManifest(manifest, files.Manifest());
  staging.Commit();
  product.Commit();
}

// The stage's closing line: counts, offset and timings.
void OdometryRun::LogSummary() const {
  const OdometrySummary& summary = summary_;
  spdlog::info("{} pairs: {} edges ok, {} failed, {} inconsistent ({} rescued by descriptors); {:.0f} inliers per edge; disparity offset "
               "{:.3f} ± {:.3f} px; {:.1f} pairs/s (decode {:.2f} s, front end {:.2f} s, motion {:.2f} s, window {:.2f} s)",
               summary.num_pairs, summary.num_ok, summary.num_failed, summary.num_inconsistent, summary.rescued,
               summary.mean_inliers,
               summary.disparity_offset_px, summary.disparity_offset_sigma_px,
               summary.num_pairs / summary.wall_time_s, summary.decode_s, summary.frontend_s, summary.motion_s,
               summary.window_s);
}

}  // namespace seamap::odometry
