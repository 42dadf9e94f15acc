// Multi-camera visual odometry over an N-camera ring (the seed method kept as
// an option to benchmark against): per camera, KLT tracks between
// consecutive images, a normalised 8-point essential matrix in RANSAC with
// the Sampson distance, decomposed with the chirality test; each camera's
// motion, taken to the vehicle frame with the scale from the stereo pair (or
// the navigation), is a hypothesis that the other cameras' matches vote for
// (inliers by the Sampson distance); the winner is refined in Ceres on every
// camera's inlier Sampson errors with the scale as a prior, which also gives
// the covariance.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/camera/stereo_rig.h"

namespace seamap::odometry {

struct MultiCameraOptions {
  int max_features = 300;         // per camera image
  double sigma_px = 0.5;          // 1-sigma of a tracked feature
  double inlier_px = 1.5;         // Sampson distance inlier gate (px)
  int ransac_iterations = 300;    // per camera, at most (adaptive)
  int min_inliers = 15;           // per camera for a hypothesis; over all cameras for the result
};

struct MultiCameraResult {
  bool ok = false;
  std::string reason;
  Rigid3 motion;  // vehicle frames: x_previous = motion x_this
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();  // (r, t), left perturbation
  int winner = -1;                   // the camera whose hypothesis won the vote
  int votes = 0;                     // inlier matches over all cameras for the winner
  std::vector<int> matches;          // per camera
};

class MultiCameraVo {
 public:
  // `ring`: each camera in the vehicle frame (work/ingest/ring.yaml).
  MultiCameraVo(std::vector<RingCamera> ring, const MultiCameraOptions& options);
  // Tracks this pair's ring images (grey, one per camera) from the previous
  // pair's and estimates the vehicle's motion; `scale_m` (> 0): the length of
  // the vehicle's translation from the stereo pair or the navigation, with
  // its 1-sigma. `predicted` (optional): the expected vehicle motion, which
  // seeds the tracking with the seafloor taken level `ground_m` below the
  // vehicle (z down). The first call only detects.
  MultiCameraResult Process(const std::vector<cv::Mat>& images, double scale_m, double scale_sigma_m,
                            const Rigid3* predicted = nullptr, double ground_m = 0.0);

 private:
  struct View {
    std::vector<cv::Mat> pyramid;
    std::vector<cv::Point2f> points;
  };
  std::vector<RingCamera> ring_;
  MultiCameraOptions options_;
  std::vector<View> previous_;
  std::vector<cv::Mat> k_, d_;
};

}  // namespace seamap::odometry
