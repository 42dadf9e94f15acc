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
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rigid3.h"
#include "seamap/optimize/mission_graph.h"

namespace seamap {

class OptionTable;

struct LoopOptions {
  // Hypotheses.
  double min_overlap = 0.3;        // footprint overlap fraction that counts as overlapping, (0, 1]
  double min_probability = 0.05;   // of overlapping by min_overlap, to test a pair, (0, 1]
  int min_separation = 2;          // pairs apart at least (2: every non-consecutive pair), >= 2
  int max_hypotheses = 20000;      // tested per round at most (the most probable first), >= 1
  int max_rounds = 4;              // optimise / hypothesise / verify rounds at most, >= 1
  // Appearance-only candidates (a bag of visual words over the features:
  // OpenCV's k-means vocabulary, tf-idf weighted, cosine similarity): auto =
  // for missions without navigation or altitude, always, never.
  std::string appearance = "auto";
  bool footprint_candidates = true;    // false: appearance only (navigation too poor to trust)
  int vocabulary_words = 256;          // [16, 100000]
  int appearance_candidates = 5;       // most similar images per image, >= 1
  double appearance_min_similarity = 0.05;  // [0, 1]
  // Verification.
  std::string features = "sift";   // sift | orb
  int max_features = 1500;         // per left image, >= 50
  double ratio = 0.8;              // Lowe's ratio test, (0, 1)
  // Guided matching: a feature's match sought only within 3 sigma of where
  // the graph's predicted relative pose puts it (the ratio test among those).
  bool guided = true;
  int min_inliers = 25;            // >= 6
  double min_spread = 0.05;        // inliers' bounding box over the image area, [0, 1]
  double gate_chi2 = 35.89;        // measured vs predicted relative pose, 6 dof (0.99999), > 0
  double sigma_px = 1.0;           // SIFT position noise (px), > 0
  // Refinement: corners tracked by KLT from the coarse (SIFT) motion into the
  // other pair's derotated image, and the motion estimated again from them.
  bool refine = true;
  double refined_sigma_px = 0.3;   // KLT position noise (px), > 0
  // Each accepted loop's inlier points kept as tracks for the bundle
  // adjustment (evenly through the inliers), [0, 100000].
  int track_points = 100;
  int threads = 2;                 // feature extraction and matching, [1, 256]
  int seed = 1;                    // RANSAC and the probability's samples
  MissionGraphOptions graph;       // the `optimize` section

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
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

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap loops`.
void AddLoopsCommand(CLI::App* app);
}  // namespace seamap
