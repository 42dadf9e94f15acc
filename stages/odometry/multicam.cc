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

// A camera's motion taken to the vehicle frame (x_previous = r_v x_this + t_v).
struct Hypothesis {
  Eigen::Matrix3d r_v;
  Eigen::Vector3d t_v;
  int camera;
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

// The KLT starts of `points` (pixels of `camera`'s previous image, intrinsics
// `k`, distortion `d`) under the predicted vehicle motion, the features taken
// to lie on a level seafloor ground_m below the vehicle; a feature whose ray
// misses it, or which leaves the image, starts where it was.
std::vector<cv::Point2f> PredictedStarts(const RingCamera& camera, const cv::Mat& k, const cv::Mat& d,
                                         const std::vector<cv::Point2f>& points, const Rigid3& predicted,
                                         double ground_m) {
  std::vector<cv::Point2f> next = points;
  std::vector<cv::Point2f> rays;
  cv::undistortPoints(points, rays, k, d);
  const Rigid3& mount = camera.rig_from_camera;
  const Rigid3 this_from_previous = (predicted * mount).Inverse();  // camera now <- vehicle before
  for (size_t i = 0; i < rays.size(); ++i) {
    const Eigen::Vector3d ray = mount.rotation * Eigen::Vector3d(rays[i].x, rays[i].y, 1.0);
    if (ray.z() < 0.05) continue;
    const double lambda = (ground_m - mount.translation.z()) / ray.z();
    if (lambda <= 0) continue;
    const Eigen::Vector3d x = this_from_previous * (mount.translation + lambda * ray);
    if (x.z() <= 0.05) continue;
    const Eigen::Vector2d p = camera.camera.Project(x);
    if (camera.camera.InImage(p, 0)) next[i] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return next;
}

// KLT of `points` from `previous_pyramid` into `pyramid`, starting at `next`,
// forward-backward checked: the pairs (previous pixel in `a`, this one in `b`)
// that pass and land inside `image`.
void TrackForwardBackward(const std::vector<cv::Mat>& previous_pyramid, const std::vector<cv::Mat>& pyramid,
                          const std::vector<cv::Point2f>& points, std::vector<cv::Point2f> next, const cv::Mat& image,
                          std::vector<cv::Point2f>* a, std::vector<cv::Point2f>* b) {
  std::vector<cv::Point2f> back;
  std::vector<uchar> ok, ok_back;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_pyramid, pyramid, points, next, ok, error, cv::Size(kWindowPx, kWindowPx), kLevels,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  back = points;
  cv::calcOpticalFlowPyrLK(pyramid, previous_pyramid, next, back, ok_back, error, cv::Size(kWindowPx, kWindowPx),
                           kLevels, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  for (size_t k = 0; k < next.size(); ++k) {
    if (!ok[k] || !ok_back[k] || cv::norm(back[k] - points[k]) > 1.0) continue;
    if (next[k].x < 0 || next[k].y < 0 || next[k].x >= image.cols || next[k].y >= image.rows) continue;
    a->push_back(points[k]);
    b->push_back(next[k]);
  }
}

// Pixel pairs of a camera (intrinsics `k`, distortion `d`) as normalised
// correspondences; `a` not empty.
Correspondences Normalised(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, const cv::Mat& k,
                           const cv::Mat& d) {
  Correspondences out;
  std::vector<cv::Point2f> na, nb;
  cv::undistortPoints(a, na, k, d);
  cv::undistortPoints(b, nb, k, d);
  for (size_t i = 0; i < na.size(); ++i) {
    out.previous.emplace_back(na[i].x, na[i].y, 1.0);
    out.current.emplace_back(nb[i].x, nb[i].y, 1.0);
  }
  return out;
}

// RANSAC over normalised 8-point essential matrices of one camera's
// correspondences (samples drawn from `rng`), scored by their Sampson inliers
// within `gate`; at most max_iterations, fewer once the inlier ratio allows.
// The best matrix in `best_e` (zero when none); returns its inlier count.
int RansacEssential(const Correspondences& m, double gate, int max_iterations, std::mt19937* rng,
                    Eigen::Matrix3d* best_e) {
  const int count = static_cast<int>(m.previous.size());
  std::uniform_int_distribution<int> pick(0, count - 1);
  *best_e = Eigen::Matrix3d::Zero();
  int best = 0, iterations = max_iterations;
  for (int it = 0; it < iterations; ++it) {
    std::vector<int> sample;
    while (sample.size() < 8) {
      const int k = pick(*rng);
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
    const int inliers = CountInliers(e, m, gate, nullptr);
    if (inliers > best) {
      best = inliers;
      *best_e = e;
      const double w = static_cast<double>(inliers) / count;
      const double needed = std::log(1e-3) / std::log(std::max(1e-12, 1.0 - std::pow(w, 8)));
      iterations = std::min(max_iterations, static_cast<int>(std::ceil(needed)) + 10);
    }
  }
  return best;
}

// The vehicle motion that camera `c` (mounted at `mount`, vehicle_from_camera)
// sees: its essential matrix `e` decomposed with the chirality test on its
// inliers within `gate` (OpenCV: x_this = R x_previous + t), taken to the
// vehicle frame with the translation's length scale_m. False when fewer than
// min_inliers pass the chirality test or no translation has that length.
bool CameraHypothesis(const Eigen::Matrix3d& e, const Correspondences& m, double gate, int c, const Rigid3& mount_pose,
                      double scale_m, int min_inliers, Hypothesis* h) {
  std::vector<int> inliers;
  CountInliers(e, m, gate, &inliers);
  std::vector<cv::Point2d> a, b;
  for (int k : inliers) {
    a.emplace_back(m.previous[k].x(), m.previous[k].y());
    b.emplace_back(m.current[k].x(), m.current[k].y());
  }
  cv::Mat e_cv, r_cv, t_cv;
  cv::eigen2cv(e, e_cv);
  if (cv::recoverPose(e_cv, a, b, r_cv, t_cv, 1.0, cv::Point2d(0, 0)) < min_inliers) return false;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(r_cv, r);
  cv::cv2eigen(t_cv, t);
  // The camera's motion (x_previous = r_c x_this + s u) to the vehicle's,
  // with s from the step length: |s a + b| = scale_m.
  const Eigen::Matrix3d r_c = r.transpose();
  const Eigen::Vector3d u = (-(r.transpose() * t)).normalized();
  const Eigen::Matrix3d r_m = mount_pose.RotationMatrix();
  const Eigen::Vector3d mount = mount_pose.translation;
  h->camera = c;
  h->r_v = r_m * r_c * r_m.transpose();
  const Eigen::Vector3d dir = r_m * u, offset = mount - h->r_v * mount;
  const double ab = dir.dot(offset), disc = ab * ab - offset.squaredNorm() + scale_m * scale_m;
  if (disc < 0) return false;
  h->t_v = (-ab + std::sqrt(disc)) * dir + offset;
  return true;
}

// Per camera with enough matches: its RANSAC essential matrix (drawn from
// `rng`, camera after camera) as a vehicle motion hypothesis.
std::vector<Hypothesis> RingHypotheses(const std::vector<RingCamera>& ring, const std::vector<Correspondences>& matched,
                                       const std::vector<double>& gate, double scale_m,
                                       const MultiCameraOptions& options, std::mt19937* rng) {
  std::vector<Hypothesis> hypotheses;
  for (size_t c = 0; c < ring.size(); ++c) {
    const Correspondences& m = matched[c];
    if (static_cast<int>(m.previous.size()) < std::max(8, options.min_inliers)) continue;
    Eigen::Matrix3d e;
    if (RansacEssential(m, gate[c], options.ransac_iterations, rng, &e) < options.min_inliers) continue;
    Hypothesis h;
    const int camera = static_cast<int>(c);
    if (CameraHypothesis(e, m, gate[c], camera, ring[c].rig_from_camera, scale_m, options.min_inliers, &h)) {
      hypotheses.push_back(h);
    }
  }
  return hypotheses;
}

// The hypothesis with the most votes (inlier matches over every camera of the
// ring; the first of equals), its votes in `best_votes`. `hypotheses` not empty.
const Hypothesis& Vote(const std::vector<Hypothesis>& hypotheses, const std::vector<RingCamera>& ring,
                       const std::vector<Correspondences>& matched, const std::vector<double>& gate, int* best_votes) {
  *best_votes = -1;
  const Hypothesis* winner = nullptr;
  for (const Hypothesis& h : hypotheses) {
    int votes = 0;
    for (size_t c = 0; c < ring.size(); ++c) {
      const Eigen::Matrix3d e =
          CameraEssential<double>(h.r_v, h.t_v, ring[c].rig_from_camera.RotationMatrix(), ring[c].rig_from_camera.translation);
      votes += CountInliers(e, matched[c], gate[c], nullptr);
    }
    if (votes > *best_votes) {
      *best_votes = votes;
      winner = &h;
    }
  }
  return *winner;
}

// The covariance of a solved problem's two parameter blocks (6 parameters)
// from its Jacobian there, symmetrised; false when the normal matrix is singular.
bool SolvedCovariance(ceres::Problem* problem, Matrix6d* covariance) {
  ceres::CRSMatrix jac;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr, nullptr, &jac);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jac.num_rows, jac.num_cols);
  for (int r = 0; r < jac.num_rows; ++r) {
    for (int k = jac.rows[r]; k < jac.rows[r + 1]; ++k) j(r, jac.cols[k]) = jac.values[k];
  }
  const Matrix6d h = j.transpose() * j;
  const Eigen::FullPivLU<Matrix6d> lu(h);
  if (!lu.isInvertible()) return false;
  *covariance = lu.inverse();
  *covariance = 0.5 * (*covariance + covariance->transpose());
  return true;
}

// Refinement of the `winner` in Ceres on every camera's inlier Sampson errors
// (1-sigma sigma_px) with the step length (scale_m, 1-sigma scale_sigma_m) as
// a prior: `out`'s motion, covariance, winner, votes and ok, else its reason.
void Refine(const Hypothesis& winner, const std::vector<RingCamera>& ring, const std::vector<Correspondences>& matched,
            const std::vector<double>& gate, double sigma_px, double scale_m, double scale_sigma_m,
            MultiCameraResult* out) {
  MotionProblem motion(Eigen::Quaterniond(winner.r_v), winner.t_v);
  ceres::Problem& problem = motion.problem;
  double* const q = motion.q;
  double* const t = motion.t;
  int votes = 0;
  std::vector<int> inliers;
  for (size_t c = 0; c < ring.size(); ++c) {
    const Eigen::Matrix3d r_m = ring[c].rig_from_camera.RotationMatrix();
    const Eigen::Vector3d mount = ring[c].rig_from_camera.translation;
    inliers.clear();
    CountInliers(CameraEssential<double>(winner.r_v, winner.t_v, r_m, mount), matched[c], gate[c], &inliers);
    votes += static_cast<int>(inliers.size());
    for (int k : inliers) {
      auto* cost = new ceres::AutoDiffCostFunction<SampsonCost, 1, 4, 3>(new SampsonCost{
          r_m, mount, matched[c].previous[k], matched[c].current[k], ring[c].camera.fx / sigma_px});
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
    out->reason = "refinement failed: " + summary.message;
    return;
  }
  if (!SolvedCovariance(&problem, &out->covariance)) {
    out->reason = "degenerate geometry (singular normal matrix)";
    return;
  }
  out->motion = motion.Motion();
  out->winner = winner.camera;
  out->votes = votes;
  out->ok = true;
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
      const View& before = previous_[c];
      std::vector<cv::Point2f> next = before.points;
      if (predicted != nullptr && ground_m > 0) {
        next = PredictedStarts(ring_[c], k_[c], d_[c], before.points, *predicted, ground_m);
      }
      std::vector<cv::Point2f> a, b;
      TrackForwardBackward(before.pyramid, views[c].pyramid, before.points, std::move(next), images[c], &a, &b);
      out.matches.push_back(static_cast<int>(a.size()));
      if (!a.empty()) matched[c] = Normalised(a, b, k_[c], d_[c]);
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
  const std::vector<Hypothesis> hypotheses = RingHypotheses(ring_, matched, gate, scale_m, options_, &rng);
  if (hypotheses.empty()) {
    out.reason = "no camera of the ring gave an essential matrix with enough inliers";
    return out;
  }
  int best_votes = 0;
  const Hypothesis& winner = Vote(hypotheses, ring_, matched, gate, &best_votes);
  if (best_votes < options_.min_inliers) {
    out.reason = fmt::format("the best hypothesis has {} votes (< {})", best_votes, options_.min_inliers);
    return out;
  }
  Refine(winner, ring_, matched, gate, options_.sigma_px, scale_m, scale_sigma_m, &out);
  return out;
}

}  // namespace seamap::odometry
