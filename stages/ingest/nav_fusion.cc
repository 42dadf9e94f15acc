#include "nav_fusion.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"

namespace seamap::ingest {
namespace {

// State: north, east (m); compass error b0, bc, bs (rad); DVL scale error s.
constexpr int kN = 6;
using Vec = Eigen::Matrix<double, kN, 1>;
using Mat = Eigen::Matrix<double, kN, kN>;

Eigen::Matrix2d Rot(double a) {
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}

// Heading error at measured heading h: b0 + bc cos h + bs sin h.
Eigen::Vector3d HeadingBasis(double h) { return {1.0, std::cos(h), std::sin(h)}; }

// The true increment for the state: (1 - s) Rz(-dh) d, and its Jacobian.
Eigen::Vector2d Increment(const Vec& x, double heading, const Eigen::Vector2d& d, Mat* f) {
  const Eigen::Vector3d basis = HeadingBasis(heading);
  const double dh = x.segment<3>(2).dot(basis);
  const Eigen::Vector2d rotated = Rot(-dh) * d;
  const Eigen::Vector2d g = (1.0 - x(5)) * rotated;
  if (f != nullptr) {
    f->setIdentity();
    Eigen::Matrix2d j;
    j << 0, -1, 1, 0;
    const Eigen::Vector2d dg_ddh = -(j * g);
    for (int i = 0; i < 3; ++i) f->block<2, 1>(0, 2 + i) = dg_ddh * basis(i);
    f->block<2, 1>(0, 5) = -rotated;
  }
  return g;
}

}  // namespace

FusionResult FuseNavigation(const DeadReckoning& dr, const std::vector<NavFix>& fixes, const FusionOptions& o,
                            const std::string& source) {
  const size_t n = dr.time_s.size();
  SEAMAP_CHECK(n >= 2 && dr.increment_ne_m.size() == n - 1 && dr.increment_sigma_m.size() == n - 1);
  FusionResult result;
  // Dead reckoning alone, from the origin; shifted to the start below.
  std::vector<Eigen::Vector2d> dr_track(n, Eigen::Vector2d::Zero());
  for (size_t k = 1; k < n; ++k) dr_track[k] = dr_track[k - 1] + dr.increment_ne_m[k - 1];
  auto dr_at = [&](double t) {
    const size_t k = std::upper_bound(dr.time_s.begin(), dr.time_s.end(), t) - dr.time_s.begin();
    if (k == 0) return dr_track.front();
    if (k >= n) return dr_track.back();
    const double u = (t - dr.time_s[k - 1]) / (dr.time_s[k] - dr.time_s[k - 1]);
    return Eigen::Vector2d((1 - u) * dr_track[k - 1] + u * dr_track[k]);
  };
  std::vector<const NavFix*> usable;
  if (o.use_fixes) {
    for (const NavFix& f : fixes) {
      if (f.time_s >= dr.time_s.front() && f.time_s <= dr.time_s.back()) usable.push_back(&f);
    }
  }

  Vec x = Vec::Zero();
  Mat p = Mat::Zero();
  if (dr.has_start) {
    x.head<2>() = dr.start_ne_m;
    p(0, 0) = p(1, 1) = o.initial_sigma_h_m * o.initial_sigma_h_m;
  } else {
    if (usable.empty()) {
      throw InputError(source, 0,
                       "no start position for dead reckoning: no fix lies in the navigation span "
                       "(give navigation.initial_position or a fix sensor)");
    }
    // Median of the first five fixes, each carried back to the start along the DR.
    std::vector<double> north, east;
    for (size_t i = 0; i < usable.size() && i < 5; ++i) {
      const Eigen::Vector2d back = usable[i]->position_ne_m - dr_at(usable[i]->time_s);
      north.push_back(back.x());
      east.push_back(back.y());
    }
    std::nth_element(north.begin(), north.begin() + north.size() / 2, north.end());
    std::nth_element(east.begin(), east.begin() + east.size() / 2, east.end());
    x.head<2>() = Eigen::Vector2d(north[north.size() / 2], east[east.size() / 2]);
    // The median of a few fixes, plus the drift they carry back: a fix's sigma, doubled.
    const double s = 2.0 * usable.front()->sigma_h_m;
    p(0, 0) = p(1, 1) = s * s;
  }
  const double sh = o.sigma.heading_rad;
  p(2, 2) = p(3, 3) = p(4, 4) = sh * sh;
  p(5, 5) = o.sigma.dvl_scale * o.sigma.dvl_scale;
  for (size_t k = 0; k < n; ++k) dr_track[k] += x.head<2>();

  // Forward filter, keeping what the smoother needs.
  std::vector<Vec> xf(n), xp(n);
  std::vector<Mat> pf(n), pp(n), fk(n);
  size_t next = 0;
  xp[0] = x;
  pp[0] = p;
  for (size_t k = 0; k < n; ++k) {
    // Fixes in [t_k, t_k+1): compare with the state moved on by the fraction of this step.
    const double t_end = k + 1 < n ? dr.time_s[k + 1] : dr.time_s[k] + 1e-9;
    while (next < usable.size() && usable[next]->time_s < t_end) {
      const NavFix& f = *usable[next++];
      Eigen::Vector2d ahead = Eigen::Vector2d::Zero();
      if (k + 1 < n) {
        const double u = (f.time_s - dr.time_s[k]) / (dr.time_s[k + 1] - dr.time_s[k]);
        ahead = u * Increment(x, dr.rpy_rad[k].z(), dr.increment_ne_m[k], nullptr);
      }
      FixDecision d;
      d.fix = f;
      d.innovation_ne_m = f.position_ne_m - (x.head<2>() + ahead);
      const Eigen::Matrix2d s = p.topLeftCorner<2, 2>() + Eigen::Matrix2d::Identity() * f.sigma_h_m * f.sigma_h_m;
      const Eigen::Matrix2d s_inv = s.inverse();
      d.mahalanobis2 = d.innovation_ne_m.dot(s_inv * d.innovation_ne_m);
      d.accepted = d.mahalanobis2 <= o.gate_chi2;
      if (d.accepted) {
        const Eigen::Matrix<double, kN, 2> gain = p.leftCols<2>() * s_inv;
        x += gain * d.innovation_ne_m;
        // Joseph form keeps P symmetric and positive.
        Mat ikh = Mat::Identity();
        ikh.leftCols<2>() -= gain;
        p = ikh * p * ikh.transpose() + gain * (f.sigma_h_m * f.sigma_h_m) * gain.transpose();
        ++result.num_accepted;
      } else {
        ++result.num_rejected;
        spdlog::warn("{}: fix is {:.1f} m from the predicted position (Mahalanobis {:.1f} > {:.1f}): rejected", f.where,
                     d.innovation_ne_m.norm(), std::sqrt(d.mahalanobis2), std::sqrt(o.gate_chi2));
      }
      result.fixes.push_back(d);
    }
    xf[k] = x;
    pf[k] = p;
    if (k + 1 == n) break;
    const double dt = dr.time_s[k + 1] - dr.time_s[k];
    Mat f;
    const Eigen::Vector2d& inc = dr.increment_ne_m[k];
    x.head<2>() += Increment(x, dr.rpy_rad[k].z(), inc, &f);
    Mat q = Mat::Zero();
    const double sv = dr.increment_sigma_m[k];
    q.topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() * sv * sv;
    const Eigen::Vector2d across(-inc.y(), inc.x());  // white compass noise moves the step sideways
    q.topLeftCorner<2, 2>() += across * across.transpose() * o.sigma.heading_noise_rad * o.sigma.heading_noise_rad;
    q(2, 2) = o.bias_random_walk_rad * o.bias_random_walk_rad * dt;
    p = f * p * f.transpose() + q;
    fk[k] = f;
    xp[k + 1] = x;
    pp[k + 1] = p;
  }

  // Rauch-Tung-Striebel smoother.
  std::vector<Vec> xs(n);
  std::vector<Mat> ps(n);
  xs[n - 1] = xf[n - 1];
  ps[n - 1] = pf[n - 1];
  for (size_t k = n - 1; k-- > 0;) {
    const Mat c = pf[k] * fk[k].transpose() * pp[k + 1].ldlt().solve(Mat::Identity());
    xs[k] = xf[k] + c * (xs[k + 1] - xp[k + 1]);
    ps[k] = pf[k] + c * (ps[k + 1] - pp[k + 1]) * c.transpose();
    ps[k] = 0.5 * (ps[k] + ps[k].transpose());
  }

  result.samples.resize(n);
  result.dr_ne_m = dr_track;
  const double s_rp = o.sigma.roll_pitch_rad, s_d = o.sigma.depth_m, s_hn = o.sigma.heading_noise_rad;
  for (size_t k = 0; k < n; ++k) {
    FusedSample& s = result.samples[k];
    s.time_s = dr.time_s[k];
    const double h = dr.rpy_rad[k].z();
    const Eigen::Vector3d basis = HeadingBasis(h);
    s.position_ned_m << xs[k](0), xs[k](1), dr.depth_m[k];
    s.rpy_rad = dr.rpy_rad[k];
    s.rpy_rad.z() = std::remainder(h - xs[k].segment<3>(2).dot(basis), 2 * M_PI);
    s.altitude_m = dr.altitude_m[k];
    s.covariance.setZero();
    s.covariance.topLeftCorner<2, 2>() = ps[k].topLeftCorner<2, 2>();
    s.covariance(2, 2) = s_d * s_d;
    s.covariance(3, 3) = s.covariance(4, 4) = s_rp * s_rp;
    // heading = measured - error: its variance and its covariance with the position.
    s.covariance(5, 5) = basis.dot(ps[k].block<3, 3>(2, 2) * basis) + s_hn * s_hn;
    const Eigen::Vector2d cross = -ps[k].block<2, 3>(0, 2) * basis;
    s.covariance.block<2, 1>(0, 5) = cross;
    s.covariance.block<1, 2>(5, 0) = cross.transpose();
    if (k > 0) result.distance_m += (s.position_ned_m - result.samples[k - 1].position_ned_m).head<2>().norm();
  }
  result.error_model = xs[0].tail<4>();
  result.error_model_sigma = ps[0].bottomRightCorner<4, 4>().diagonal().cwiseSqrt();
  return result;
}

}  // namespace seamap::ingest
