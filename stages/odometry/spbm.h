// Stereo point-cloud back-mapping egomotion (spbm), the seed method kept as
// an option to benchmark against: the features are split at the median
// disparity, the far ones give the rotation (their bearings barely move with
// the translation) and the near ones the translation (a mean weighted by
// each point's inverse covariance, so by distance); each track's disparity
// is smoothed over the last few pairs (in disparity, where the noise is
// Gaussian: averaging triangulated points would keep their depth bias); a motion-consistency layer drops
// features that do not move with the rest (fish, vehicles); and an iterated
// EKF over the sequence of motions (constant velocity, or the navigation
// prior when there is one) fuses it all.
#pragma once

#include <random>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/stereo_motion.h"

namespace seamap::odometry {

struct SpbmOptions {
  double inlier_chi2 = 7.81;        // motion-consistency gate of a 3D correspondence (chi-square 3 dof)
  int min_inliers = 15;
  double min_inlier_fraction = 0.2;
  int smoothing_pairs = 3;          // a track's point is smoothed over about this many pairs
  int iterations = 5;               // iterated EKF update (Gauss-Newton) steps
  int ransac_iterations = 200;      // when the predicted motion explains too few features
  // Constant-velocity process noise per pair (rad, m): how much the motion may change.
  double velocity_sigma_rad = 0.02, velocity_sigma_m = 0.1;
};

class Spbm {
 public:
  Spbm(const RectifiedCamera& camera, double sigma_px, const SpbmOptions& options);
  // Forgets the tracks and the velocity (after a failed edge).
  void Reset();
  // The motion between the previous pair and this one. `tracks[k]`: the
  // track of correspondence k. `prior` and `prior_covariance` (optional): the
  // navigation's motion and covariance (rectified frames, (r, t) with a
  // left rotation perturbation); without them the previous motion predicts.
  MotionEstimate Estimate(std::vector<Correspondence> c, const std::vector<int64_t>& tracks, const Rigid3* prior,
                          const Eigen::Matrix<double, 6, 6>* prior_covariance, std::mt19937* rng);

 private:
  struct Smoothed {
    double disparity_px = 0, variance_px2 = 0;
  };
  // The EKF's prediction of the motion (rectified frames, (r, t) with a left
  // rotation perturbation); not valid without a prior or a velocity.
  struct Prediction {
    bool valid = false;
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  };
  // The point and covariance of a left pixel (u, v) at a disparity with its variance.
  void Triangulate(const Eigen::Vector2d& left, double disparity, double variance, Eigen::Vector3d* point,
                   Eigen::Matrix3d* covariance) const;
  // The `from` points of the continuing tracks triangulated again at their smoothed disparities.
  void TriangulateSmoothed(const std::vector<int64_t>& tracks, std::vector<Correspondence>* c) const;
  // The navigation's motion when given, else constant velocity.
  Prediction Predict(const Rigid3* prior, const Eigen::Matrix<double, 6, 6>* prior_covariance) const;
  // The first pass's inliers and the motion (r, t) they start from.
  std::vector<int> FirstInliers(const std::vector<Correspondence>& c, const Prediction& prediction, std::mt19937* rng,
                                Eigen::Matrix3d* r, Eigen::Vector3d* t) const;
  // The iterated EKF update of (r, t) on the inliers; `p_minus_inverse`: the
  // prediction's information (zero without one).
  void IteratedUpdate(const std::vector<Correspondence>& c, const std::vector<int>& inliers, const Prediction& prediction,
                      const Eigen::Matrix<double, 6, 6>& p_minus_inverse, Eigen::Matrix3d* r, Eigen::Vector3d* t) const;
  // The tracks' disparities for the next pair, smoothed with the motion (r, t).
  void SmoothDisparities(const std::vector<Correspondence>& c, const std::vector<int64_t>& tracks,
                         const std::vector<int>& inliers, const Eigen::Matrix3d& r, const Eigen::Vector3d& t);

  RectifiedCamera camera_;
  double sigma_px_;
  SpbmOptions options_;
  std::unordered_map<int64_t, Smoothed> smoothed_;  // per track, in the latest pair
  bool has_velocity_ = false;
  Rigid3 velocity_;
  Eigen::Matrix<double, 6, 6> velocity_covariance_ = Eigen::Matrix<double, 6, 6>::Identity();
};

}  // namespace seamap::odometry
