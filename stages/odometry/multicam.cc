#include "multicam.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "seamap/camera/stereo_costs.h"
#include "frontend.h"
#include "seamap/geometry/rotation.h"

namespace seamap::odometry {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

constexpr int kWindowPx = 21, kLevels = 5;

// The essential matrix of camera `c` (vehicle_from_camera `mount`) when the
// vehicle moves by `vehicle` (x_previous = vehicle x_this): x_this^T E x_previous = 0.
template <typename T>
Eigen::Matrix<T, 3, 3> CameraEssential(const Eigen::Matrix<T, 3, 3>& r_v, const Eigen::Matrix<T, 3, 1>& t_v,
                                       const Eigen::Matrix3d& r_m, const Eigen::Vector3d& m) {
  const Eigen::Matrix<T, 3, 3> rm = r_m.cast<T>();
  const Eigen::Matrix<T, 3, 3> r_c = rm.transpose() * r_v * rm;  // camera: x_previous = r_c x_this + t_c
  const Eigen::Matrix<T, 3, 1> t_c = rm.transpose() * (r_v * m.cast<T>() + t_v - m.cast<T>());
  const Eigen::Matrix<T, 3, 3> r = r_c.transpose();  // x_this = r x_previous + t
  const Eigen::Matrix<T, 3, 1> t = -(r_c.transpose() * t_c);
  return Skew<T>(t) * r;
}

// Signed Sampson error of a normalised correspondence, in pixels over sigma.
template <typename T>
T SampsonResidual(const Eigen::Matrix<T, 3, 3>& e, const Eigen::Vector3d& x_previous, const Eigen::Vector3d& x_this) {
  const Eigen::Matrix<T, 3, 1> a = e * x_previous.cast<T>(), b = e.transpose() * x_this.cast<T>();
  const T den = a.x() * a.x() + a.y() * a.y() + b.x() * b.x() + b.y() * b.y();
  return x_this.cast<T>().dot(a) / ceres::sqrt(den + T(1e-30));
}

struct SampsonCost {
  Eigen::Matrix3d r_m;
  Eigen::Vector3d m, x_previous, x_this;
  double scale;  // focal length / sigma
  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    T r[9];
    ceres::QuaternionToRotation(q, r);
    const Eigen::Matrix<T, 3, 3> r_v = Eigen::Map<const Eigen::Matrix<T, 3, 3, Eigen::RowMajor>>(r);
    const Eigen::Matrix<T, 3, 1> t_v(t[0], t[1], t[2]);
    residual[0] = SampsonResidual<T>(CameraEssential<T>(r_v, t_v, r_m, m), x_previous, x_this) * T(scale);
    return true;
  }
};

struct ScaleCost {
  double length, sigma;
  template <typename T>
  bool operator()(const T* t, T* residual) const {
    residual[0] = (ceres::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) - T(length)) / T(sigma);
    return true;
  }
};

struct Correspondences {
  std::vector<Eigen::Vector3d> previous, current;  // normalised, homogeneous
};

// The correspondences within `gate` of the essential matrix by the Sampson
// distance (squared, normalised coordinates); their indices when asked.
int CountInliers(const Eigen::Matrix3d& e, const Correspondences& c, double gate, std::vector<int>* inliers) {
  cv::Matx33d f;
  cv::eigen2cv(e, f);
  int n = 0;
  for (size_t k = 0; k < c.previous.size(); ++k) {
    const Eigen::Vector3d& a = c.previous[k];
    const Eigen::Vector3d& b = c.current[k];
    if (cv::sampsonDistance(cv::Vec3d(a.x(), a.y(), a.z()), cv::Vec3d(b.x(), b.y(), b.z()), f) <= gate) {
      ++n;
      if (inliers != nullptr) inliers->push_back(static_cast<int>(k));
    }
  }
  return n;
}

}  // namespace

MultiCameraVo::MultiCameraVo(std::vector<RingCamera> ring, const MultiCameraOptions& options)
    : ring_(std::move(ring)), options_(options) {
  for (const RingCamera& c : ring_) {
    k_.push_back(CameraMatrixCv(c.camera));
    d_.push_back(DistortionCv(c.camera));
  }
}

MultiCameraResult MultiCameraVo::Process(const std::vector<cv::Mat>& images, double scale_m, double scale_sigma_m,
                                         const Rigid3* predicted, double ground_m) {
  MultiCameraResult out;
  const size_t n = ring_.size();
  std::vector<View> views(n);
  std::vector<Correspondences> matched(n);
  std::vector<double> gate(n);
  std::mt19937 rng(2024);
  for (size_t c = 0; c < n; ++c) {
    cv::Mat image;
    HighPass(images[c], 6.0, &image);  // the strobe's falloff moves with the vehicle
    cv::buildOpticalFlowPyramid(image, views[c].pyramid, cv::Size(kWindowPx, kWindowPx), kLevels);
    gate[c] = std::pow(options_.inlier_px / ring_[c].camera.fx, 2);
    if (previous_.size() == n && !previous_[c].points.empty()) {
      // KLT from the previous image, forward-backward checked.
      std::vector<cv::Point2f> next = previous_[c].points, back;
      std::vector<uchar> ok, ok_back;
      std::vector<float> error;
      if (predicted != nullptr && ground_m > 0) {
        // Seeded by the predicted motion, the features taken to lie on a
        // level seafloor ground_m below the vehicle.
        std::vector<cv::Point2f> rays;
        cv::undistortPoints(previous_[c].points, rays, k_[c], d_[c]);
        const Rigid3& mount = ring_[c].rig_from_camera;
        const Rigid3 this_from_previous = (*predicted * mount).Inverse();  // camera now <- vehicle before
        for (size_t k = 0; k < rays.size(); ++k) {
          const Eigen::Vector3d ray = mount.rotation * Eigen::Vector3d(rays[k].x, rays[k].y, 1.0);
          if (ray.z() < 0.05) continue;
          const double lambda = (ground_m - mount.translation.z()) / ray.z();
          if (lambda <= 0) continue;
          const Eigen::Vector3d x = this_from_previous * (mount.translation + lambda * ray);
          if (x.z() <= 0.05) continue;
          const Eigen::Vector2d p = ring_[c].camera.Project(x);
          if (ring_[c].camera.InImage(p, 0)) next[k] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
        }
      }
      cv::calcOpticalFlowPyrLK(previous_[c].pyramid, views[c].pyramid, previous_[c].points, next, ok, error,
                               cv::Size(kWindowPx, kWindowPx), kLevels,
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                               cv::OPTFLOW_USE_INITIAL_FLOW);
      back = previous_[c].points;
      cv::calcOpticalFlowPyrLK(views[c].pyramid, previous_[c].pyramid, next, back, ok_back, error,
                               cv::Size(kWindowPx, kWindowPx), kLevels,
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                               cv::OPTFLOW_USE_INITIAL_FLOW);
      std::vector<cv::Point2f> a, b;
      for (size_t k = 0; k < next.size(); ++k) {
        if (!ok[k] || !ok_back[k] || cv::norm(back[k] - previous_[c].points[k]) > 1.0) continue;
        if (next[k].x < 0 || next[k].y < 0 || next[k].x >= images[c].cols || next[k].y >= images[c].rows) continue;
        a.push_back(previous_[c].points[k]);
        b.push_back(next[k]);
      }
      out.matches.push_back(static_cast<int>(a.size()));
      if (!a.empty()) {
        std::vector<cv::Point2f> na, nb;
        cv::undistortPoints(a, na, k_[c], d_[c]);
        cv::undistortPoints(b, nb, k_[c], d_[c]);
        for (size_t k = 0; k < na.size(); ++k) {
          matched[c].previous.emplace_back(na[k].x, na[k].y, 1.0);
          matched[c].current.emplace_back(nb[k].x, nb[k].y, 1.0);
        }
      }
    } else {
      out.matches.push_back(0);
    }
    cv::goodFeaturesToTrack(image, views[c].points, options_.max_features, 0.01, 8.0);
  }
  const bool first = previous_.size() != n;
  previous_ = std::move(views);
  if (first) {
    out.reason = "first pair of the ring";
    return out;
  }
  if (!(scale_m > 0)) {
    out.reason = "no scale (neither the stereo pair nor the navigation gave the step length)";
    return out;
  }

  // Per camera: RANSAC over normalised 8-point essential matrices, Sampson inliers.
  struct Hypothesis {
    Eigen::Matrix3d r_v;
    Eigen::Vector3d t_v;
    int camera;
  };
  std::vector<Hypothesis> hypotheses;
  for (size_t c = 0; c < n; ++c) {
    const Correspondences& m = matched[c];
    const int count = static_cast<int>(m.previous.size());
    if (count < std::max(8, options_.min_inliers)) continue;
    std::uniform_int_distribution<int> pick(0, count - 1);
    Eigen::Matrix3d best_e = Eigen::Matrix3d::Zero();
    int best = 0, iterations = options_.ransac_iterations;
    for (int it = 0; it < iterations; ++it) {
      std::vector<int> sample;
      while (sample.size() < 8) {
        const int k = pick(rng);
        if (std::find(sample.begin(), sample.end(), k) == sample.end()) sample.push_back(k);
      }
      std::vector<cv::Point2d> a, b;
      for (int k : sample) {
        a.emplace_back(m.previous[k].x(), m.previous[k].y());
        b.emplace_back(m.current[k].x(), m.current[k].y());
      }
      const cv::Mat f = cv::findFundamentalMat(a, b, cv::FM_8POINT);
      if (f.rows != 3 || f.cols != 3) continue;
      Eigen::Matrix3d e;
      cv::cv2eigen(f, e);
      // The nearest essential matrix: two equal singular values, one zero.
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
      e = svd.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * svd.matrixV().transpose();
      const int inliers = CountInliers(e, m, gate[c], nullptr);
      if (inliers > best) {
        best = inliers;
        best_e = e;
        const double w = static_cast<double>(inliers) / count;
        const double needed = std::log(1e-3) / std::log(std::max(1e-12, 1.0 - std::pow(w, 8)));
        iterations = std::min(options_.ransac_iterations, static_cast<int>(std::ceil(needed)) + 10);
      }
    }
    if (best < options_.min_inliers) continue;
    // Decomposition with the chirality test (OpenCV: x_this = R x_previous + t).
    std::vector<int> inliers;
    CountInliers(best_e, m, gate[c], &inliers);
    std::vector<cv::Point2d> a, b;
    for (int k : inliers) {
      a.emplace_back(m.previous[k].x(), m.previous[k].y());
      b.emplace_back(m.current[k].x(), m.current[k].y());
    }
    cv::Mat e_cv, r_cv, t_cv;
    cv::eigen2cv(best_e, e_cv);
    if (cv::recoverPose(e_cv, a, b, r_cv, t_cv, 1.0, cv::Point2d(0, 0)) < options_.min_inliers) continue;
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    cv::cv2eigen(r_cv, r);
    cv::cv2eigen(t_cv, t);
    // The camera's motion (x_previous = r_c x_this + s u) to the vehicle's,
    // with s from the step length: |s a + b| = scale_m.
    const Eigen::Matrix3d r_c = r.transpose();
    const Eigen::Vector3d u = (-(r.transpose() * t)).normalized();
    const Eigen::Matrix3d r_m = ring_[c].rig_from_camera.RotationMatrix();
    const Eigen::Vector3d mount = ring_[c].rig_from_camera.translation;
    Hypothesis h;
    h.camera = static_cast<int>(c);
    h.r_v = r_m * r_c * r_m.transpose();
    const Eigen::Vector3d dir = r_m * u, offset = mount - h.r_v * mount;
    const double ab = dir.dot(offset), disc = ab * ab - offset.squaredNorm() + scale_m * scale_m;
    if (disc < 0) continue;
    h.t_v = (-ab + std::sqrt(disc)) * dir + offset;
    hypotheses.push_back(h);
  }
  if (hypotheses.empty()) {
    out.reason = "no camera of the ring gave an essential matrix with enough inliers";
    return out;
  }
  // Each hypothesis gets the votes of every camera's matches.
  int best_votes = -1;
  const Hypothesis* winner = nullptr;
  for (const Hypothesis& h : hypotheses) {
    int votes = 0;
    for (size_t c = 0; c < n; ++c) {
      const Eigen::Matrix3d e =
          CameraEssential<double>(h.r_v, h.t_v, ring_[c].rig_from_camera.RotationMatrix(), ring_[c].rig_from_camera.translation);
      votes += CountInliers(e, matched[c], gate[c], nullptr);
    }
    if (votes > best_votes) {
      best_votes = votes;
      winner = &h;
    }
  }
  if (best_votes < options_.min_inliers) {
    out.reason = fmt::format("the best hypothesis has {} votes (< {})", best_votes, options_.min_inliers);
    return out;
  }
  // Refinement on every camera's inlier Sampson errors with the step length as a prior.
  const Eigen::Quaterniond q0(winner->r_v);
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  double t[3] = {winner->t_v.x(), winner->t_v.y(), winner->t_v.z()};
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  problem.AddParameterBlock(q, 4, new LeftRotationManifold);
  problem.AddParameterBlock(t, 3);
  int votes = 0;
  std::vector<int> inliers;
  for (size_t c = 0; c < n; ++c) {
    const Eigen::Matrix3d r_m = ring_[c].rig_from_camera.RotationMatrix();
    const Eigen::Vector3d mount = ring_[c].rig_from_camera.translation;
    inliers.clear();
    CountInliers(CameraEssential<double>(winner->r_v, winner->t_v, r_m, mount), matched[c], gate[c], &inliers);
    votes += static_cast<int>(inliers.size());
    for (int k : inliers) {
      auto* cost = new ceres::AutoDiffCostFunction<SampsonCost, 1, 4, 3>(new SampsonCost{
          r_m, mount, matched[c].previous[k], matched[c].current[k], ring_[c].camera.fx / options_.sigma_px});
      problem.AddResidualBlock(cost, new ceres::HuberLoss(2.0), q, t);
    }
  }
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ScaleCost, 1, 3>(new ScaleCost{scale_m, scale_sigma_m}),
                           nullptr, t);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 20;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    out.reason = "refinement failed: " + summary.message;
    return out;
  }
  ceres::CRSMatrix jac;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr, nullptr, &jac);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jac.num_rows, jac.num_cols);
  for (int r = 0; r < jac.num_rows; ++r) {
    for (int k = jac.rows[r]; k < jac.rows[r + 1]; ++k) j(r, jac.cols[k]) = jac.values[k];
  }
  const Matrix6d h = j.transpose() * j;
  const Eigen::FullPivLU<Matrix6d> lu(h);
  if (!lu.isInvertible()) {
    out.reason = "degenerate geometry (singular normal matrix)";
    return out;
  }
  out.covariance = lu.inverse();
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  out.motion = Rigid3(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
  out.winner = winner->camera;
  out.votes = votes;
  out.ok = true;
  return out;
}

}  // namespace seamap::odometry
