// Relative motion of a stereo rig from triangulated feature correspondences:
// RANSAC over minimal 3-point sets (closed-form SVD registration, Mahalanobis
// inliers), then a robust Ceres refinement of either the ML 3D registration
// error or the two-pair stereo reprojection error, with the pose covariance
// from the Gauss-Newton normal matrix (points marginalised).
#pragma once

#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/geometry/rigid3.h"

namespace seamap {

// A feature seen in both pairs, in the rectified geometry: the pixels
// (u_left, v, u_right) and the triangulated point with its covariance.
struct Correspondence {
  Eigen::Vector3d obs_from = Eigen::Vector3d::Zero(), obs_to = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_from = Eigen::Vector3d::Zero(), p_to = Eigen::Vector3d::Zero();
  Eigen::Matrix3d c_from = Eigen::Matrix3d::Identity(), c_to = Eigen::Matrix3d::Identity();
};

struct RectifiedCamera {
  double fx = 1, fy = 1, cx = 0, cy = 0, baseline_m = 1;
};

struct MotionOptions {
  std::string objective = "ml3d";  // ml3d | reprojection
  std::string loss = "huber";      // huber | cauchy | none
  double loss_scale = 2.0;         // in sigmas
  double sigma_px = 0.5;
  int ransac_iterations = 200;
  double inlier_chi2 = 7.81;       // chi-square, 3 dof, 0.95
  int min_inliers = 15;
  double min_inlier_fraction = 0.2;  // of the matches; fewer: a wrong consensus is likely
  double max_relative_depth_sigma = 0.1;
  size_t max_refine_points = 200;      // reprojection: points in the bundle adjustment at most  // ml3d: points with a worse depth are left out (when enough remain)
  // Covariance scaled by the a posteriori variance factor of the fit (>= 1 only).
  bool scale_covariance = true;
  // Reprojection objective: the stereo pair's disparity offset (px), a
  // Gaussian prior on it, and whether to estimate it with the motion.
  double offset_px = 0.0, offset_sigma_px = 1.0;
  bool estimate_offset = true;
};

struct MotionEstimate {
  bool ok = false;
  std::string reason;
  Rigid3 to_in_from;                        // x_from = T x_to (rectified left frames)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();  // (r, t), left perturbation
  int inliers = 0;
  double variance_factor = 1.0;             // a posteriori: 2 cost / (m - n)
  double offset_px = 0.0, offset_variance = 0.0;  // estimated disparity offset (reprojection objective)
  std::vector<int> inlier_index;
};

MotionEstimate EstimateMotion(const std::vector<Correspondence>& c, const RectifiedCamera& camera,
                              const MotionOptions& options, std::mt19937* rng);

// The covariance over (r, t) of a motion T expressed in another frame,
// T' = S T S^-1 with S a rotation (as from a rectified to a raw camera frame).
Eigen::Matrix<double, 6, 6> RotateCovariance(const Eigen::Matrix<double, 6, 6>& c, const Eigen::Matrix3d& s);

// Closed-form rigid registration (Umeyama without scale): T with p_from = T p_to.
Rigid3 RegisterPoints(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to);

// The covariance of a correspondence's registration residual
// p_from - (R p_to + t), and the residual's squared Mahalanobis length.
Eigen::Matrix3d RegistrationCovariance(const Correspondence& c, const Eigen::Matrix3d& r);
double RegistrationMahalanobis2(const Correspondence& c, const Eigen::Matrix3d& r, const Eigen::Vector3d& t);

// RANSAC over minimal 3-point sets (closed-form registration, collinear sets
// skipped), inliers within `gate` (chi-square 3 dof), stopping once an
// all-inlier sample is 99.9 % certain: the hypothesis with most inliers
// (no inliers when no sample gave any).
struct Consensus {
  Rigid3 motion;
  std::vector<int> inliers;
};
Consensus RansacRegistration(const std::vector<Correspondence>& c, double gate, int max_iterations, std::mt19937* rng);

}  // namespace seamap
