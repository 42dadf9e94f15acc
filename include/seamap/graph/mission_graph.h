// The mission's pose graph (Mahon et al.'s view-based SLAM): one vehicle
// pose per image pair in local NED, with navigation factors (depth, roll,
// pitch and heading absolute; dead-reckoning increments relative; USBL/GPS
// fixes absolute), visual odometry edges and loop closures between left
// cameras, optimised in Ceres (SPARSE_NORMAL_CHOLESKY on CHOLMOD, whose AMD
// ordering keeps the fill-in low), loop closures under dynamic covariance
// scaling; then the marginal (and requested cross) covariances.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/stereo_rig.h"
#include "seamap/core/options.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/loops.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rigid3.h"

namespace seamap {

// Options: the table in stages/core/graph/mission_graph.cc (the `optimize` section's ba_ keys).
struct BundleOptions {
  bool enabled;
  double sigma_px, huber_sigmas, outlier_chi2;
  std::string solver;
  double loop_sigma_px;
  int min_loop_points;
  bool refine_rig;

  BundleOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// The `optimize` stage's options: the mission graph's (the loops stage uses them too). Options:
// the table in stages/core/graph/mission_graph.cc (`seamap optimize --help`, configs/default.yaml).
struct OptimizeOptions {
  double dr_sigma_fraction, dr_sigma_floor_m, dr_heading_sigma_deg;
  double heading_sigma_floor_deg, attitude_sigma_floor_deg, depth_sigma_floor_m;
  bool use_fixes;
  double dcs_phi;
  int max_iterations, threads;
  BundleOptions bundle;  // used when the input has tracks

  OptimizeOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// What the graph is made of. `priors` and `vehicle_from_camera` have one
// entry per pair (vertex k = pair k); camera-only surveys have priors with
// has_prior false (then the first pose holds the gauge).
struct MissionGraphInput {
  std::vector<PosePrior> priors;
  std::vector<Rigid3> vehicle_from_camera;
  std::vector<OdometryEdge> odometry;   // only the `ok` ones are used
  std::vector<LoopClosure> loops;       // only the accepted ones are used
  std::vector<PositionFix> fixes;       // only the accepted ones are used
  std::vector<PosePrior> navigation;    // the navigation at the sensor rate (to carry a fix to its pair's time)
  // Camera-only surveys: where odometry failed, the odometry-only
  // trajectory's step (world_from_camera per pair) bridges the gap weakly.
  std::vector<Rigid3> bridge_world_from_camera;
  // The image pairs and the stereo rig they were taken with, and (for the
  // bundle adjustment; empty: none) every observation of the feature tracks
  // (raw pixels, pair index).
  std::vector<ImagePair> pairs;
  StereoRig rig;
  std::vector<TrackObservation> tracks;
  // The accepted loops' inlier points, each a track seen in its loop's two
  // pairs (track ids of their own: they never join the odometry's).
  std::vector<TrackObservation> loop_tracks;
};

struct MissionGraphResult {
  std::vector<Rigid3> world_from_vehicle;  // per pair
  // Per pair, 6x6 over (rx ry rz tx ty tz): the vehicle rotation perturbed on
  // the left in the world frame, the position additive (m).
  std::vector<Eigen::Matrix<double, 6, 6>> covariance;
  // The requested pairs (i, j) and their cross covariances cov(pose i, pose j).
  std::vector<std::pair<int, int>> cross_pairs;
  std::vector<Eigen::Matrix<double, 6, 6>> cross_covariance;
  // Per accepted loop (input order): its final DCS weight s^2 and chi-square
  // (a loop whose points are in the bundle adjustment: 1 and NaN).
  std::vector<double> loop_weight, loop_chi2;
  int loops_in_bundle = 0;  // loops whose inlier points replaced their edge
  Rigid3 right_from_left;   // the rig's (refined with bundle.refine_rig)
  // Chi-square of the factors at the optimum, summed per type, with their counts.
  struct FactorStatistics {
    std::string type;
    int count = 0, dof = 0;
    double chi2 = 0;
  };
  std::vector<FactorStatistics> factors;
  int iterations = 0;
  double solve_s = 0, covariance_s = 0;
  std::string termination;
  // Bundle adjustment: the tracks' points (world frame) and their ids (an
  // odometry track's id; a loop track's id t as -1 - t), the observations
  // kept and dropped, the RMS reprojection error of those kept.
  std::vector<Eigen::Vector3d> points;
  std::vector<int64_t> point_tracks;
  int observations = 0, observations_dropped = 0;
  double reprojection_rms_px = 0;
  std::vector<double> reprojection_errors_px;  // per kept observation: the larger image's error
  struct PointObservation {
    int point = 0, pair = 0;
    Eigen::Vector4d px;  // u_left, v_left, u_right, v_right (raw pixels)
  };
  std::vector<PointObservation> point_observations;  // the kept ones, as reprojection_errors_px
};

// The inputs of the graph from a workspace after `seamap odometry` (loop
// closures from OUT/products/loops.csv when `with_loops`, the rig and the
// feature tracks when `with_tracks`).
MissionGraphInput LoadMissionGraphInput(const Workspace& workspace, bool with_loops, bool with_tracks);

// Given the optimised poses and their marginal covariances: the pairs whose
// cross covariance is wanted.
using CrossPairsOf = std::function<std::vector<std::pair<int, int>>(const MissionGraphResult&)>;

// Builds and optimises the graph from `initial` (world_from_vehicle per
// pair; empty = the priors, or the odometry-only trajectory for a
// camera-only survey) and recovers the marginal covariance of every pose,
// then the cross covariances of the pairs `cross_pairs_of` names (may be
// empty). `source` names the data in errors. Throws FormatError when the
// graph leaves a pose unconstrained.
MissionGraphResult OptimizeMissionGraph(const OptimizeOptions& options, const MissionGraphInput& input,
                                        const std::vector<Rigid3>& initial, const CrossPairsOf& cross_pairs_of,
                                        const std::string& source);

// The covariance over (r, t) that the graph gives a dead-reckoning increment
// `step` (vehicle k+1 in vehicle k): diagonal, per `options`.
Eigen::Matrix<double, 6, 6> DeadReckoningCovariance(const OptimizeOptions& options, const Rigid3& step);

// The relative pose of the left cameras of pairs i and j (j in i's frame)
// from the vehicle poses, and its 6x6 covariance over (r, t) (left
// perturbation of the relative rotation) by first-order propagation of the
// joint covariance [[Cii, Cij], [Cij^T, Cjj]] of the two vehicle poses.
void RelativeCameraPose(const Rigid3& world_from_vehicle_i, const Rigid3& world_from_vehicle_j,
                        const Rigid3& vehicle_from_camera_i, const Rigid3& vehicle_from_camera_j,
                        const Eigen::Matrix<double, 6, 6>& cii, const Eigen::Matrix<double, 6, 6>& cjj,
                        const Eigen::Matrix<double, 6, 6>& cij, Rigid3* to_in_from,
                        Eigen::Matrix<double, 6, 6>* covariance);

}  // namespace seamap
