// `seamap loops`: loop-closure hypotheses from the pose uncertainty (the
// probability that two images' seafloor footprints overlap, from the joint
// distribution of their poses), verified by wide-baseline stereo matching
// (SIFT, RANSAC 3-point registration, Ceres refinement of the stereo
// reprojection error) and a chi-square test against the prediction; the
// accepted loops go into the mission graph, which is optimised again, and
// new hypotheses are drawn until no new loop is found.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/footprint.h"
#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rigid3.h"
#include "seamap/graph/mission_graph.h"

namespace seamap {

// Options: the table in stages/loops/loops.cc (`seamap loops --help`, configs/default.yaml).
struct LoopOptions {
  double min_overlap, min_probability;
  int min_separation, max_hypotheses, max_rounds;
  std::string appearance;
  bool footprint_candidates;
  int vocabulary_words, appearance_candidates;
  double appearance_min_similarity;
  std::string features;
  int max_features;
  double ratio;
  bool guided;
  int min_inliers;
  double min_spread, gate_chi2, sigma_px;
  bool refine;
  double refined_sigma_px;
  int track_points, threads, seed;
  OptimizeOptions graph;  // the `optimize` section (its own table)

  LoopOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// The probability that the footprints of cameras i and j overlap by at least
// `min_overlap`, from the vehicle poses' joint Gaussian: footprint j moves
// relative to footprint i by the linearised relative (north, east, yaw) of
// the two camera centres, sampled `samples` times (a fixed sequence from
// `seed`: deterministic).
struct FootprintCamera {
  Rigid3 world_from_vehicle, vehicle_from_camera;
  Eigen::Matrix<double, 6, 6> covariance;  // (r, t), left perturbation of the vehicle pose
  double floor_z = 0;                      // seafloor depth below this camera (m, NED)
};
double OverlapProbability(const FootprintCamera& i, const FootprintCamera& j, const Eigen::Matrix<double, 6, 6>& cross,
                          const Eigen::Matrix3d& k, int width, int height, double min_overlap, int samples,
                          unsigned seed);

struct LoopSummary {
  int rounds = 0, hypotheses = 0, accepted = 0;
  int rejected_matching = 0, rejected_gate = 0;
  double hypotheses_s = 0, verification_s = 0, optimize_s = 0;
};

// Runs the stage on a workspace after `seamap odometry`: writes
// OUT/products/loops.csv and OUT/work/loops/manifest.json.
LoopSummary RunLoops(const LoopOptions& options, const Workspace& workspace);

}  // namespace seamap
