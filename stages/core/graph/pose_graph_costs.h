// The Ceres cost functors of the pose-graph optimiser (templated for
// autodiff): the chordal relaxation's, and the refinement's on SE-Sync's
// objective and on g2o's full chi-square, 2-D and 3-D. Internal to the
// optimize stage; here so that tests can check their Jacobians.
#pragma once

#include <cmath>

#include <ceres/ceres.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace seamap::pose_graph {

template <typename T>
T NormalizeAngle(const T& a) {
  const T two_pi(2.0 * M_PI);
  return a - two_pi * ceres::floor((a + T(M_PI)) / two_pi);
}

// --- the chordal relaxation: rotations as unconstrained D x D matrices. Row r
// of R_j - R_i R_ij involves only row r of each matrix, so the relaxation
// splits into D problems over the rows, all with the same sparsity. ---
template <int D>
struct ChordalRowCost {
  Eigen::Matrix<double, D, D> r_ij;
  double sqrt_kappa;
  template <typename T>
  bool operator()(const T* row_i, const T* row_j, T* residual) const {
    for (int c = 0; c < D; ++c) {
      T x(0.0);
      for (int k = 0; k < D; ++k) x += row_i[k] * r_ij(k, c);
      residual[c] = sqrt_kappa * (row_j[c] - x);
    }
    return true;
  }
};

// Translations with the rotations fixed: sqrt(tau) (t_j - t_i - R_i t_ij).
template <int D>
struct TranslationCost {
  Eigen::Matrix<double, D, 1> ri_tij;
  double sqrt_tau;
  template <typename T>
  bool operator()(const T* ti, const T* tj, T* residual) const {
    for (int k = 0; k < D; ++k) residual[k] = sqrt_tau * (tj[k] - ti[k] - ri_tij[k]);
    return true;
  }
};

// --- refinement, 3-D: quaternion [x y z w] (Eigen order) + translation ---
template <typename T>
Eigen::Matrix<T, 3, 3> RotationOf(const T* q) {
  return Eigen::Map<const Eigen::Quaternion<T>>(q).toRotationMatrix();
}

struct SeSync3Cost {
  Eigen::Matrix3d r_ij;
  Eigen::Vector3d t_ij;
  double sqrt_kappa, sqrt_tau;
  template <typename T>
  bool operator()(const T* qi, const T* ti, const T* qj, const T* tj, T* residual) const {
    const Eigen::Matrix<T, 3, 3> ri = RotationOf(qi), rj = RotationOf(qj);
    const Eigen::Matrix<T, 3, 3> e = rj - ri * r_ij.cast<T>();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) residual[3 * r + c] = sqrt_kappa * e(r, c);
    const Eigen::Matrix<T, 3, 1> d = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(tj) -
                                     Eigen::Map<const Eigen::Matrix<T, 3, 1>>(ti) - ri * t_ij.cast<T>();
    for (int k = 0; k < 3; ++k) residual[9 + k] = sqrt_tau * d[k];
    return true;
  }
};

// g2o's EDGE_SE3:QUAT error: delta = measured^-1 (T_i^-1 T_j), e = (delta.t,
// delta.q.vec() with w >= 0), whitened by the upper Cholesky factor.
struct Full3Cost {
  Eigen::Quaterniond q_ij;
  Eigen::Vector3d t_ij;
  Eigen::Matrix<double, 6, 6> sqrt_information;
  template <typename T>
  bool operator()(const T* qi_, const T* ti_, const T* qj_, const T* tj_, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qi(qi_), qj(qj_);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> ti(ti_), tj(tj_);
    const Eigen::Quaternion<T> qi_inv = qi.conjugate();
    const Eigen::Quaternion<T> q_rel = qi_inv * qj;
    const Eigen::Matrix<T, 3, 1> t_rel = qi_inv * (tj - ti);
    const Eigen::Quaternion<T> m_inv = q_ij.conjugate().cast<T>();
    Eigen::Quaternion<T> q_err = m_inv * q_rel;
    const Eigen::Matrix<T, 3, 1> t_err = m_inv * (t_rel - t_ij.cast<T>());
    if (q_err.w() < T(0.0)) q_err.coeffs() = -q_err.coeffs();
    Eigen::Matrix<T, 6, 1> e;
    e << t_err, q_err.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }
};

// A 3-D cost over (q_i, t_i, q_j, t_j) as one over two 7-vector poses
// (q then t), so each pose is one block of the normal matrix.
template <typename Cost>
struct OnPoses {
  Cost cost;
  template <typename T>
  bool operator()(const T* pi, const T* pj, T* residual) const {
    return cost(pi, pi + 4, pj, pj + 4, residual);
  }
};

// --- refinement, 2-D: angle + translation ---
template <typename T>
Eigen::Matrix<T, 2, 2> Rotation2(const T& theta) {
  const T c = ceres::cos(theta), s = ceres::sin(theta);
  Eigen::Matrix<T, 2, 2> r;
  r << c, -s, s, c;
  return r;
}

struct SeSync2Cost {
  double theta_ij;
  Eigen::Vector2d t_ij;
  double sqrt_kappa, sqrt_tau;
  template <typename T>
  bool operator()(const T* thi, const T* ti, const T* thj, const T* tj, T* residual) const {
    const Eigen::Matrix<T, 2, 2> ri = Rotation2(thi[0]);
    const Eigen::Matrix<T, 2, 2> e = Rotation2(thj[0]) - ri * Rotation2(T(theta_ij));
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c) residual[2 * r + c] = sqrt_kappa * e(r, c);
    const Eigen::Matrix<T, 2, 1> d = Eigen::Map<const Eigen::Matrix<T, 2, 1>>(tj) -
                                     Eigen::Map<const Eigen::Matrix<T, 2, 1>>(ti) - ri * t_ij.cast<T>();
    residual[4] = sqrt_tau * d[0];
    residual[5] = sqrt_tau * d[1];
    return true;
  }
};

// g2o's EDGE_SE2 error: delta = measured^-1 (T_i^-1 T_j) as (x, y, theta).
struct Full2Cost {
  double theta_ij;
  Eigen::Vector2d t_ij;
  Eigen::Matrix3d sqrt_information;
  template <typename T>
  bool operator()(const T* thi, const T* ti, const T* thj, const T* tj, T* residual) const {
    const Eigen::Matrix<T, 2, 1> d(tj[0] - ti[0], tj[1] - ti[1]);
    const Eigen::Matrix<T, 2, 1> t_rel = Rotation2(thi[0]).transpose() * d;
    const Eigen::Matrix<T, 2, 1> t_err = Rotation2(T(theta_ij)).transpose() * (t_rel - t_ij.cast<T>());
    Eigen::Matrix<T, 3, 1> e(t_err[0], t_err[1], NormalizeAngle(thj[0] - thi[0] - T(theta_ij)));
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }
};

}  // namespace seamap::pose_graph
