#include "seamap/camera/stereo_motion.h"

#include <algorithm>
#include <cmath>
#include <array>
#include <memory>

#include <ceres/ceres.h>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <fmt/format.h>

#include "seamap/camera/stereo_costs.h"

namespace seamap {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

double Mahalanobis2(const Correspondence& c, const Rigid3& t) {
  return RegistrationMahalanobis2(c, t.RotationMatrix(), t.translation);
}

Eigen::Matrix3d Whitening(const Correspondence& c, const Eigen::Matrix3d& r) {
  const Eigen::Matrix3d l = RegistrationCovariance(c, r).llt().matrixL();
  return l.inverse();  // W with W S W^T = I
}

// One robust refinement from `initial` over the correspondences `best`, with
// the pose covariance; false (with result->reason) when it fails.
bool Refine(const std::vector<Correspondence>& c, const std::vector<int>& best, const Rigid3& best_t,
            const RectifiedCamera& camera, const MotionOptions& o, MotionEstimate* result) {
  MotionEstimate& out = *result;
  // Not a MotionProblem: Ceres orders the blocks of an elimination group by
  // address, and these stack blocks' order fixes the last bits of the result.
  const Eigen::Quaterniond q0 = best_t.rotation;
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  double t[3] = {best_t.translation.x(), best_t.translation.y(), best_t.translation.z()};
  ceres::Problem problem(MotionProblem::OwningManifolds());
  problem.AddParameterBlock(q, 4, new LeftRotationManifold);
  problem.AddParameterBlock(t, 3);
  std::vector<std::array<double, 3>> points;
  const RectifiedStereo stereo = RectifiedStereo::Of(camera, o.sigma_px);
  const bool reprojection = o.objective == "reprojection";
  double offset = o.offset_px;
  const bool with_offset = reprojection && o.estimate_offset;
  if (reprojection) {
    // The bundle adjustment's cost grows with its points: at most
    // max_refine_points of the inliers, evenly strided (they are spread over
    // the image by the bucketing).
    std::vector<int> use;
    const size_t stride = std::max<size_t>(1, (best.size() + o.max_refine_points - 1) / o.max_refine_points);
    for (size_t k = 0; k < best.size(); k += stride) use.push_back(best[k]);
    points.resize(use.size());
    for (size_t k = 0; k < use.size(); ++k) {
      const Correspondence& m = c[use[k]];
      points[k] = {m.p_from.x(), m.p_from.y(), m.p_from.z()};
      problem.AddResidualBlock(StereoFromCost::Create(stereo, m.obs_from), MakeLoss(o.loss, o.loss_scale), points[k].data(), &offset);
      problem.AddResidualBlock(StereoToCost::Create(stereo, m.obs_to), MakeLoss(o.loss, o.loss_scale), q, t, points[k].data(), &offset);
    }
    if (with_offset) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OffsetPrior, 1, 1>(new OffsetPrior{o.offset_px, o.offset_sigma_px}),
                               nullptr, &offset);
    } else {
      problem.SetParameterBlockConstant(&offset);
    }
  } else {
    // The first-order covariance of a triangulated point describes it only
    // while its depth is well determined; farther points (relative depth
    // sigma above max_relative_depth_sigma) bias the ML 3D registration and
    // are left out when enough near ones remain.
    const Eigen::Matrix3d r0 = best_t.RotationMatrix();
    auto near = [&](const Correspondence& m) {
      return std::sqrt(m.c_from(2, 2)) < o.max_relative_depth_sigma * m.p_from.z() &&
             std::sqrt(m.c_to(2, 2)) < o.max_relative_depth_sigma * m.p_to.z();
    };
    const int n_near = static_cast<int>(std::count_if(best.begin(), best.end(), [&](int i) { return near(c[i]); }));
    const bool all = n_near < o.min_inliers;
    for (int i : best) {
      if (!all && !near(c[i])) continue;
      problem.AddResidualBlock(Registration3dCost::Create(c[i].p_from, c[i].p_to, Whitening(c[i], r0)), MakeLoss(o.loss, o.loss_scale), q, t);
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = reprojection ? ceres::SPARSE_SCHUR : ceres::DENSE_QR;
  if (reprojection) {
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (auto& p : points) ordering->AddElementToGroup(p.data(), 0);
    ordering->AddElementToGroup(q, 1);
    ordering->AddElementToGroup(t, 1);
    ordering->AddElementToGroup(&offset, 1);
    solver.linear_solver_ordering.reset(ordering);
  }
  solver.max_num_iterations = 20;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    out.reason = "refinement failed: " + summary.message;
    return false;
  }

  // Covariance from the normal matrix, points marginalised (Schur complement).
  ceres::Problem::EvaluateOptions eval;
  eval.parameter_blocks = {q, t};
  const int np = with_offset ? 7 : 6;  // the motion (and the offset) before the points
  if (with_offset) eval.parameter_blocks.push_back(&offset);
  for (auto& p : points) eval.parameter_blocks.push_back(p.data());
  double cost = 0;
  ceres::CRSMatrix jac;
  problem.Evaluate(eval, &cost, nullptr, nullptr, &jac);
  const int cols = jac.num_cols;  // np + 3 * points
  Eigen::MatrixXd h_pose = Eigen::MatrixXd::Zero(np, np);
  std::vector<Eigen::Matrix3d> h_pp(points.size(), Eigen::Matrix3d::Zero());
  std::vector<Eigen::MatrixXd> h_xp(points.size(), Eigen::MatrixXd::Zero(np, 3));
  std::vector<double> row(static_cast<size_t>(cols));
  for (int r = 0; r < jac.num_rows; ++r) {
    std::fill(row.begin(), row.end(), 0.0);
    int point = -1;
    for (int k = jac.rows[r]; k < jac.rows[r + 1]; ++k) {
      row[static_cast<size_t>(jac.cols[k])] = jac.values[k];
      if (jac.cols[k] >= np) point = (jac.cols[k] - np) / 3;
    }
    Eigen::Map<const Eigen::VectorXd> jx(row.data(), np);
    h_pose += jx * jx.transpose();
    if (point >= 0) {
      Eigen::Map<const Eigen::Vector3d> jp(row.data() + np + 3 * point);
      h_pp[point] += jp * jp.transpose();
      h_xp[point] += jx * jp.transpose();
    }
  }
  for (size_t k = 0; k < points.size(); ++k) h_pose -= h_xp[k] * h_pp[k].inverse() * h_xp[k].transpose();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(h_pose);
  if (!lu.isInvertible()) {
    out.reason = "degenerate geometry (singular normal matrix)";
    return false;
  }
  const Eigen::MatrixXd full = lu.inverse();
  out.covariance = full.topLeftCorner<6, 6>();
  out.offset_px = offset;
  out.offset_variance = with_offset ? full(6, 6) : 0.0;
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  const int m = jac.num_rows, dof = m - cols;
  out.variance_factor = dof > 0 ? 2.0 * cost / dof : 1.0;
  if (o.scale_covariance && out.variance_factor > 1.0) {
    out.covariance *= out.variance_factor;
    out.offset_variance *= out.variance_factor;
  }
  out.to_in_from = Rigid3(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
  return true;
}

}  // namespace

Rigid3 RegisterPoints(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  Eigen::Matrix3Xd a(3, to.size()), b(3, from.size());
  for (size_t i = 0; i < to.size(); ++i) {
    a.col(static_cast<Eigen::Index>(i)) = to[i];
    b.col(static_cast<Eigen::Index>(i)) = from[i];
  }
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
  return Rigid3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

Eigen::Matrix3d RegistrationCovariance(const Correspondence& c, const Eigen::Matrix3d& r) {
  return c.c_from + r * c.c_to * r.transpose();
}

double RegistrationMahalanobis2(const Correspondence& c, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  const Eigen::Vector3d e = c.p_from - (r * c.p_to + t);
  return e.dot(RegistrationCovariance(c, r).ldlt().solve(e));
}

Consensus RansacRegistration(const std::vector<Correspondence>& c, double gate, int max_iterations, std::mt19937* rng) {
  Consensus best;
  const int n = static_cast<int>(c.size());
  if (n < 3) return best;
  std::uniform_int_distribution<int> pick(0, n - 1);
  int iterations = max_iterations;
  for (int it = 0; it < iterations; ++it) {
    int i0 = pick(*rng), i1 = pick(*rng), i2 = pick(*rng);
    if (i0 == i1 || i1 == i2 || i0 == i2) continue;
    const Eigen::Vector3d d1 = c[i1].p_to - c[i0].p_to, d2 = c[i2].p_to - c[i0].p_to;
    if (d1.cross(d2).norm() < 1e-6 * (d1.squaredNorm() + d2.squaredNorm())) continue;  // collinear
    const Rigid3 t = RegisterPoints({c[i0].p_from, c[i1].p_from, c[i2].p_from}, {c[i0].p_to, c[i1].p_to, c[i2].p_to});
    std::vector<int> inliers;
    for (int i = 0; i < n; ++i) {
      if (Mahalanobis2(c[i], t) <= gate) inliers.push_back(i);
    }
    if (inliers.size() > best.inliers.size()) {
      best.inliers = std::move(inliers);
      best.motion = t;
      // Adaptive stop at 99.9 % confidence of an all-inlier sample.
      const double w = static_cast<double>(best.inliers.size()) / n;
      const double needed = std::log(1e-3) / std::log(std::max(1e-12, 1.0 - w * w * w));
      iterations = std::min(max_iterations, static_cast<int>(std::ceil(needed)) + 10);
    }
  }
  return best;
}

MotionEstimate EstimateMotion(const std::vector<Correspondence>& c, const RectifiedCamera& camera,
                              const MotionOptions& o, std::mt19937* rng) {
  MotionEstimate out;
  const int n = static_cast<int>(c.size());
  if (n < std::max(3, o.min_inliers)) {
    out.reason = fmt::format("too few matches ({} < {})", n, std::max(3, o.min_inliers));
    return out;
  }
  // RANSAC over minimal sets. A minimal sample's motion is noisier than the
  // final one: RANSAC scores with a wider gate (chi-square 3 dof, 0.999), the
  // refinement with the nominal one.
  Consensus consensus = RansacRegistration(c, std::max(o.inlier_chi2, 16.27), o.ransac_iterations, rng);
  std::vector<int> best = std::move(consensus.inliers);
  const Rigid3 best_t = consensus.motion;
  if (static_cast<int>(best.size()) < o.min_inliers) {
    out.reason = fmt::format("too few inliers ({} of {} matches < {})", best.size(), n, o.min_inliers);
    return out;
  }
  // Refinement, twice: the first from the best minimal-set motion over its
  // (wide-gate) inliers, the second over the inliers at the nominal gate
  // around the refined motion. (An unweighted least-squares fit over all
  // inliers would be ruled by the far points' depth noise.)
  if (!Refine(c, best, best_t, camera, o, &out)) return out;
  std::vector<int> again;
  for (int i = 0; i < n; ++i) {
    if (Mahalanobis2(c[i], out.to_in_from) <= o.inlier_chi2) again.push_back(i);
  }
  if (static_cast<int>(again.size()) < o.min_inliers) {
    out.reason = fmt::format("too few inliers at the refined motion ({} < {})", again.size(), o.min_inliers);
    return out;
  }
  if (again.size() < o.min_inlier_fraction * n) {
    out.reason = fmt::format("inliers are {} of {} matches (below {:.0f} %): no reliable consensus", again.size(), n,
                             100 * o.min_inlier_fraction);
    return out;
  }
  best = std::move(again);
  if (!Refine(c, best, out.to_in_from, camera, o, &out)) return out;
  out.inliers = static_cast<int>(best.size());
  out.inlier_index = best;
  out.ok = true;
  return out;
}

Eigen::Matrix<double, 6, 6> RotateCovariance(const Eigen::Matrix<double, 6, 6>& c, const Eigen::Matrix3d& s) {
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  a.topLeftCorner<3, 3>() = s;
  a.bottomRightCorner<3, 3>() = s;
  return a * c * a.transpose();
}

}  // namespace seamap
