#include "seamap/optimize/mission_graph.h"

#include "mission_costs.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "seamap/core/error.h"
#include "seamap/core/options.h"
#include "seamap/camera/projection.h"
#include "seamap/camera/triangulation.h"
#include "seamap/core/timer.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

const OptionTable& BundleOptions::Table() {
  static const OptionTable table = OptionTable(
      "", "the global bundle adjustment", {
      {"bundle_adjustment", &BundleOptions::enabled, "", Range(), true,
       "bundle-adjust the feature tracks: their stereo observations (and a 3D point per track) replace the odometry "
       "edges, the loops' inlier points their loop edges; the points are eliminated first (Schur complement)"},
      {"ba_sigma_px", &BundleOptions::sigma_px, "px", Range::OpenClosed(0, 100), 0.2,
       "bundle adjustment: pixel noise of a track observation"},
      {"ba_huber_sigmas", &BundleOptions::huber_sigmas, "", Range::OpenClosed(0, 100), 2.0,
       "bundle adjustment: Huber loss beyond this many sigmas"},
      {"ba_outlier_chi2", &BundleOptions::outlier_chi2, "", Range::Above(0), 16.27,
       "bundle adjustment: observations beyond this chi-square (4 dof) after the first solve are dropped "
       "(16.27 = 0.997)"},
      {"ba_solver", &BundleOptions::solver, "", Choices{"sparse_schur", "iterative_schur"}, "sparse_schur",
       "bundle adjustment: sparse_schur, or iterative_schur (Schur-Jacobi preconditioner) for large problems"},
      {"ba_loop_sigma_px", &BundleOptions::loop_sigma_px, "px", Range::OpenClosed(0, 100), 0.6,
       "bundle adjustment: pixel noise of a loop point's observation (the loops' KLT across views; small survey "
       "1.06 mm at 0.3, 1.00 at 0.6 and 1.0)"},
      {"ba_min_loop_points", &BundleOptions::min_loop_points, "", Range::Closed(1, 100000), 10,
       "bundle adjustment: a loop's inlier points that replace its edge (fewer: the edge stays, under DCS)"},
      {"ba_refine_rig", &BundleOptions::refine_rig, "", Range(), false,
       "bundle adjustment: refine the rig's right-from-left rotation and baseline direction (its length stays: it "
       "holds the scale); for a rig whose calibration is in doubt: toe-in is weakly observable over a level "
       "seafloor (tiny survey: 0.1 deg off -> 0.01 deg)"},
  });
  return table;
}

BundleOptions::BundleOptions() { Table().SetDefaults(this); }
bool BundleOptions::Check(std::string* why) const { return Table().Check(*this, why); }

const OptionTable& OptimizeOptions::Table() {
  static const OptionTable table = OptionTable(
      "optimize", "the mission pose graph (also used inside the loops stage)", {
      {"dr_sigma_fraction", &OptimizeOptions::dr_sigma_fraction, "", Range::Closed(0.001, 1), 0.02,
       "dead-reckoning increment between consecutive pairs: per-axis translation sigma per metre travelled"},
      {"dr_sigma_floor_m", &OptimizeOptions::dr_sigma_floor_m, "m", Range::OpenClosed(0, 10), 0.005,
       "dead-reckoning increment: translation sigma at least"},
      {"dr_heading_sigma_deg", &OptimizeOptions::dr_heading_sigma_deg, "deg", Range::OpenClosed(0, 90), 0.2,
       "dead-reckoning increment: rotation (heading change) sigma per increment"},
      {"heading_sigma_floor_deg", &OptimizeOptions::heading_sigma_floor_deg, "deg", Range::OpenClosed(0, 180), 1.0,
       "absolute heading from the navigation: white noise on top of a compass bias shared by every pair (prior: "
       "the navigation's median heading sigma)"},
      {"attitude_sigma_floor_deg", &OptimizeOptions::attitude_sigma_floor_deg, "deg", Range::OpenClosed(0, 90),
       0.1, "absolute roll and pitch from the navigation: sigma at least"},
      {"depth_sigma_floor_m", &OptimizeOptions::depth_sigma_floor_m, "m", Range::OpenClosed(0, 100), 0.01,
       "absolute depth from the navigation: sigma at least"},
      {"use_fixes", &OptimizeOptions::use_fixes, "", Range(), true,
       "the accepted USBL/GPS fixes as absolute horizontal positions"},
      {"dcs_phi", &OptimizeOptions::dcs_phi, "", Range::OpenClosed(0, 1e6), 12.0,
       "dynamic covariance scaling of loop closures: chi-square (6 dof) above which a loop is scaled down (by s^2, "
       "s = 2 phi / (phi + chi2))"},
      {"max_iterations", &OptimizeOptions::max_iterations, "", Range::Closed(1, 10000), 100,
       "Levenberg-Marquardt iterations per reweighting round"},
      {"threads", &OptimizeOptions::threads, "", Range::Closed(1, 256), 1,
       "threads of the solver and of the covariance recovery"},
  }).Include("", &OptimizeOptions::bundle, BundleOptions::Table());
  return table;
}

OptimizeOptions::OptimizeOptions() { Table().SetDefaults(this); }
bool OptimizeOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
constexpr double kDeg = M_PI / 180.0;

}  // namespace

namespace mission {

Matrix6d Whitening(const Matrix6d& covariance) {
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(0.5 * (covariance + covariance.transpose()));
  const Eigen::Matrix<double, 6, 1> inv_sqrt = es.eigenvalues().cwiseMax(1e-18).cwiseSqrt().cwiseInverse();
  return inv_sqrt.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace mission

namespace {

using namespace mission;  // the cost functors

Eigen::Matrix2d Whitening2(const Eigen::Matrix2d& covariance) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (covariance + covariance.transpose()));
  const Eigen::Vector2d inv_sqrt = es.eigenvalues().cwiseMax(1e-18).cwiseSqrt().cwiseInverse();
  return inv_sqrt.asDiagonal() * es.eigenvectors().transpose();
}

// The navigation position at time t (linear between samples, clamped at the ends).
Eigen::Vector3d NavigationAt(const std::vector<PosePrior>& nav, double t) {
  auto it = std::lower_bound(nav.begin(), nav.end(), t, [](const PosePrior& p, double x) { return p.time_s < x; });
  if (it == nav.begin()) return nav.front().position_ned_m;
  if (it == nav.end()) return nav.back().position_ned_m;
  const PosePrior& b = *it;
  const PosePrior& a = *(it - 1);
  const double f = b.time_s > a.time_s ? (t - a.time_s) / (b.time_s - a.time_s) : 0.0;
  return a.position_ned_m + f * (b.position_ned_m - a.position_ned_m);
}

void StorePose(const Rigid3& pose, double* p) {
  p[0] = pose.rotation.x();
  p[1] = pose.rotation.y();
  p[2] = pose.rotation.z();
  p[3] = pose.rotation.w();
  for (int k = 0; k < 3; ++k) p[4 + k] = pose.translation[k];
}

Rigid3 LoadPose(const double* p) {
  return Rigid3(Eigen::Quaterniond(p[3], p[0], p[1], p[2]), Eigen::Vector3d(p[4], p[5], p[6]));
}

// The relative camera pose as a function of the two vehicle poses'
// left perturbations, for numeric Jacobians.
Rigid3 Perturbed(const Rigid3& pose, const Eigen::Matrix<double, 6, 1>& delta) {
  return Rigid3(Eigen::Quaterniond(RotationFromVector(delta.head<3>()) * pose.RotationMatrix()),
                pose.translation + delta.tail<3>());
}

Eigen::Matrix<double, 6, 1> RelativeError(const Rigid3& a, const Rigid3& b) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = RotationVector(Eigen::Matrix3d(a.RotationMatrix() * b.RotationMatrix().transpose()));
  e.tail<3>() = a.translation - b.translation;
  return e;
}

}  // namespace

Matrix6d DeadReckoningCovariance(const OptimizeOptions& options, const Rigid3& step) {
  const double s_t = std::max(options.dr_sigma_floor_m, options.dr_sigma_fraction * step.translation.norm());
  const double s_r = options.dr_heading_sigma_deg * kDeg;
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << s_r * s_r, s_r * s_r, s_r * s_r, s_t * s_t, s_t * s_t, s_t * s_t;
  return cov;
}

void RelativeCameraPose(const Rigid3& vi, const Rigid3& vj, const Rigid3& mi, const Rigid3& mj, const Matrix6d& cii,
                        const Matrix6d& cjj, const Matrix6d& cij, Rigid3* to_in_from, Matrix6d* covariance) {
  auto relative = [&](const Rigid3& a, const Rigid3& b) { return (a * mi).Inverse() * (b * mj); };
  *to_in_from = relative(vi, vj);
  Eigen::Matrix<double, 6, 12> j;
  const double h = 1e-6;
  for (int k = 0; k < 12; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[k % 6] = h;
    const Rigid3 plus = k < 6 ? relative(Perturbed(vi, d), vj) : relative(vi, Perturbed(vj, d));
    const Rigid3 minus = k < 6 ? relative(Perturbed(vi, -d), vj) : relative(vi, Perturbed(vj, -d));
    j.col(k) = (RelativeError(plus, *to_in_from) - RelativeError(minus, *to_in_from)) / (2 * h);
  }
  Eigen::Matrix<double, 12, 12> joint;
  joint << cii, cij, cij.transpose(), cjj;
  *covariance = j * joint * j.transpose();
}

MissionGraphResult OptimizeMissionGraph(const OptimizeOptions& options, const MissionGraphInput& input,
                                        const std::vector<Rigid3>& initial, const CrossPairsOf& cross_pairs_of,
                                        const std::string& source) {
  const int n = static_cast<int>(input.priors.size());
  if (n == 0) throw FormatError(source, "no image pairs: nothing to optimise");
  if (static_cast<int>(input.vehicle_from_camera.size()) != n) throw Error(source + ": one camera mount per pair expected");
  const bool navigation = input.priors.front().has_prior;
  // Every parameter in one buffer: the poses, the compass bias, the rig's
  // right-from-left (q, t), then the points. Ceres' covariance orders the
  // blocks by their addresses, so one buffer in a fixed order keeps the
  // covariances bit-identical from run to run.
  const size_t first_point = 7 * static_cast<size_t>(n) + 8;
  std::vector<double> parameters(first_point, 0.0);
  auto pose_of = [&](int k) { return &parameters[7 * static_cast<size_t>(k)]; };
  for (int k = 0; k < n; ++k) {
    Rigid3 start;
    if (!initial.empty()) {
      start = initial[k];
    } else if (navigation) {
      start = input.priors[k].WorldFromVehicle();
    } else if (static_cast<int>(input.bridge_world_from_camera.size()) == n) {
      start = input.bridge_world_from_camera[k] * input.vehicle_from_camera[k].Inverse();
    }
    StorePose(start, pose_of(k));
  }
  StorePose(input.rig.right_from_left, &parameters[first_point - 7]);

  // The bundle adjustment's points, from the odometry's feature tracks.
  const bool bundle = options.bundle.enabled && !input.tracks.empty();
  std::vector<double> points;
  std::vector<std::vector<const TrackObservation*>> kept;  // each point's observations
  std::vector<int> point_loop;  // per point: its loop's index in input.loops, or -1 (odometry)
  std::vector<size_t> track_factor;  // factors[] index of each observation's block
  std::vector<MissionGraphResult::PointObservation> track_obs;  // the observation of each
  MissionGraphResult result;
  if (bundle) {
    // The tracks by (source, id): the odometry's, then the loops'.
    std::map<std::pair<int, int64_t>, std::vector<const TrackObservation*>> by_track;
    for (int from_loops = 0; from_loops < 2; ++from_loops) {
      for (const TrackObservation& o : from_loops ? input.loop_tracks : input.tracks) {
        if (o.pair < 0 || o.pair >= n) {
          throw FormatError(source, fmt::format("{}track {} observed in pair {}: expected pairs 0..{}",
                                                from_loops ? "loop " : "", o.track, o.pair, n - 1));
        }
        by_track[{from_loops, o.track}].push_back(&o);
      }
    }
    std::map<std::pair<int, int>, int> loop_of;  // (from, to) -> accepted loop
    for (size_t l = 0; l < input.loops.size(); ++l) {
      if (input.loops[l].accepted) loop_of[{input.loops[l].from, input.loops[l].to}] = static_cast<int>(l);
    }
    for (auto& [key, obs] : by_track) {
      const int64_t id = key.second;
      int loop = -1;
      if (key.first == 1) {
        // A loop point: seen in its loop's two pairs.
        std::set<int> seen;
        for (const TrackObservation* o : obs) seen.insert(o->pair);
        auto it = seen.size() == 2 ? loop_of.find({*seen.begin(), *seen.rbegin()}) : loop_of.end();
        if (it == loop_of.end()) continue;  // a loop that is not accepted (or not this input's)
        loop = it->second;
      }
      // The point: the median of each observation's stereo triangulation at
      // the start poses (of two, their mean); observations that do not see it
      // (beyond the outlier gate) are left out from the start. A loop
      // point's two views are as far apart as the start poses' error, and a
      // rig to refine is off, so then the gate here is 5 times wider (a gross
      // outlier's only).
      std::vector<Eigen::Vector3d> each;
      std::vector<const TrackObservation*> valid;
      for (const TrackObservation* o : obs) {
        const TriangulatedPoint p =
            TriangulateTwoView(input.rig.left, input.rig.right, input.rig.right_from_left, {o->u_left_px, o->v_left_px},
                               {o->u_right_px, o->v_right_px}, options.bundle.sigma_px);
        if (!p.valid) continue;
        each.push_back(LoadPose(pose_of(o->pair)) * (input.vehicle_from_camera[o->pair] * p.point));
        valid.push_back(o);
      }
      if (each.size() < 2) continue;
      Eigen::Vector3d median = 0.5 * (each[0] + each[1]);
      for (int a = 0; a < 3 && each.size() > 2; ++a) {
        std::vector<double> c;
        for (const Eigen::Vector3d& e : each) c.push_back(e[a]);
        std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
        median[a] = c[c.size() / 2];
      }
      std::vector<const TrackObservation*> seeing;
      std::set<int> pairs_seeing;
      for (const TrackObservation* o : valid) {
        const Rigid3& mount = input.vehicle_from_camera[o->pair];
        const StereoTrackCost cost{input.rig.left, input.rig.right, input.rig.right_from_left.rotation, mount.rotation,
                                   input.rig.right_from_left.translation, mount.translation,
                                   Eigen::Vector4d(o->u_left_px, o->v_left_px, o->u_right_px, o->v_right_px),
                                   loop >= 0 ? options.bundle.loop_sigma_px : options.bundle.sigma_px};
        double r[4];
        if (!cost(pose_of(o->pair), median.data(), r) ||
            r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3] > options.bundle.outlier_chi2 * (loop >= 0 || options.bundle.refine_rig ? 25 : 1)) {
          ++result.observations_dropped;
          continue;
        }
        seeing.push_back(o);
        pairs_seeing.insert(o->pair);
      }
      if (pairs_seeing.size() < 2) {
        result.observations_dropped += static_cast<int>(seeing.size());
        continue;
      }
      for (int a = 0; a < 3; ++a) points.push_back(median[a]);
      result.point_tracks.push_back(key.first == 1 ? -1 - id : id);
      kept.push_back(seeing);
      point_loop.push_back(loop);
    }
  }
  // A loop's points replace its edge when there are enough of them; else
  // they are left out.
  std::map<int, int> loop_points;
  for (int l : point_loop) {
    if (l >= 0) ++loop_points[l];
  }
  auto in_bundle = [&](int l) {
    auto it = loop_points.find(l);
    return it != loop_points.end() && it->second >= options.bundle.min_loop_points;
  };
  {
    size_t w = 0;
    for (size_t m = 0; m < kept.size(); ++m) {
      if (point_loop[m] >= 0 && !in_bundle(point_loop[m])) {
        result.observations_dropped += static_cast<int>(kept[m].size());
        continue;
      }
      std::copy(&points[3 * m], &points[3 * m + 3], &points[3 * w]);
      kept[w] = kept[m];
      point_loop[w] = point_loop[m];
      result.point_tracks[w] = result.point_tracks[m];
      ++w;
    }
    points.resize(3 * w);
    kept.resize(w);
    point_loop.resize(w);
    result.point_tracks.resize(w);
  }
  parameters.insert(parameters.end(), points.begin(), points.end());
  double* const heading_bias = &parameters[7 * static_cast<size_t>(n)];
  double* const rig_q = &parameters[first_point - 7];
  double* const rig_t = rig_q + 4;
  auto point_of = [&](size_t m) { return &parameters[first_point + 3 * m]; };
  const bool refine_rig = bundle && options.bundle.refine_rig;
  auto sigma_of = [&](size_t m) { return point_loop[m] >= 0 ? options.bundle.loop_sigma_px : options.bundle.sigma_px; };

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>> manifold;
  for (int k = 0; k < n; ++k) problem.AddParameterBlock(pose_of(k), 7, &manifold);
  ceres::EigenQuaternionManifold rig_rotation;
  ceres::SphereManifold<3> rig_direction;
  if (refine_rig) {
    problem.AddParameterBlock(rig_q, 4, &rig_rotation);
    problem.AddParameterBlock(rig_t, 3, &rig_direction);
  }

  struct Factor {
    std::string type;
    ceres::ResidualBlockId id;
    int dof;
  };
  std::vector<Factor> factors;
  std::vector<bool> linked(static_cast<size_t>(std::max(0, n - 1)), false);  // pair k and k+1 connected
  const Rigid3 identity;
  auto add_relative = [&](const std::string& type, int i, int j, const Rigid3& mi, const Rigid3& mj, const Rigid3& m,
                          const Matrix6d& cov, ceres::LossFunction* loss) {
    if (i < 0 || j < 0 || i >= n || j >= n || i == j) {
      throw FormatError(source, fmt::format("{} edge between pairs {} and {}: expected pairs 0..{}", type, i, j, n - 1));
    }
    factors.push_back({type, problem.AddResidualBlock(RelativeCost::Create(mi, mj, m, cov), loss, pose_of(i), pose_of(j)), 6});
  };

  // Navigation factors.
  int fixes_used = 0;
  // The compass bias shared by every pair's heading (its prior: the
  // navigation's median heading sigma, which is mostly the bias's).
  if (navigation) {
    std::vector<double> sigmas;
    for (const PosePrior& p : input.priors) sigmas.push_back(std::sqrt(std::max(p.covariance(5, 5), 0.0)));
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    const double sigma_bias = std::max(sigmas[sigmas.size() / 2], 1e-4);
    problem.AddParameterBlock(heading_bias, 1);
    factors.push_back({"compass bias",
                       problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ScalarPriorCost, 1, 1>(
                                                    new ScalarPriorCost{sigma_bias}),
                                                nullptr, heading_bias),
                       1});
    for (int k = 0; k < n; ++k) {
      const PosePrior& p = input.priors[k];
      auto sigma = [&](int s, double floor) { return std::max(std::sqrt(std::max(p.covariance(s, s), 0.0)), floor); };
      auto* cost = new ceres::AutoDiffCostFunction<AttitudeDepthCost, 4, 7, 1>(new AttitudeDepthCost{
          p.position_ned_m.z(), p.rpy_rad[0], p.rpy_rad[1], p.rpy_rad[2], sigma(2, options.depth_sigma_floor_m),
          sigma(3, options.attitude_sigma_floor_deg * kDeg), sigma(4, options.attitude_sigma_floor_deg * kDeg),
          options.heading_sigma_floor_deg * kDeg});
      factors.push_back(
          {"navigation attitude and depth", problem.AddResidualBlock(cost, nullptr, pose_of(k), heading_bias), 4});
    }
    for (int k = 0; k + 1 < n; ++k) {
      const Rigid3 a = input.priors[k].WorldFromVehicle(), b = input.priors[k + 1].WorldFromVehicle();
      const Rigid3 step = a.Inverse() * b;
      add_relative("dead reckoning", k, k + 1, identity, identity, step, DeadReckoningCovariance(options, step), nullptr);
      linked[k] = true;
    }
    std::vector<double> times(n);
    for (int k = 0; k < n; ++k) times[k] = input.priors[k].time_s;
    if (options.use_fixes && !input.navigation.empty()) {
      for (const PositionFix& f : input.fixes) {
        if (!f.accepted) continue;
        if (f.time_s < times.front() - 60 || f.time_s > times.back() + 60) continue;
        const int k = static_cast<int>(std::min_element(times.begin(), times.end(),
                                                        [&](double a, double b) {
                                                          return std::abs(a - f.time_s) < std::abs(b - f.time_s);
                                                        }) -
                                       times.begin());
        const Eigen::Vector3d offset =
            NavigationAt(input.navigation, f.time_s) - NavigationAt(input.navigation, times[k]);
        // The offset is dead reckoning over the gap: its error adds to the fix's.
        const double s_dr = options.dr_sigma_fraction * offset.head<2>().norm();
        const double s2 = f.sigma_h_m * f.sigma_h_m + s_dr * s_dr;
        auto* cost = new ceres::AutoDiffCostFunction<HorizontalCost, 2, 7>(
            new HorizontalCost{f.position_ned_m.head<2>(), offset.head<2>(), Whitening2(Eigen::Matrix2d::Identity() * s2)});
        factors.push_back({"position fix", problem.AddResidualBlock(cost, nullptr, pose_of(k)), 2});
        ++fixes_used;
      }
    }
    if (fixes_used == 0) {
      // Without fixes nothing else holds the horizontal position: the first
      // pair's navigation prior does.
      const PosePrior& p = input.priors.front();
      auto* cost = new ceres::AutoDiffCostFunction<HorizontalCost, 2, 7>(new HorizontalCost{
          p.position_ned_m.head<2>(), Eigen::Vector2d::Zero(), Whitening2(p.covariance.topLeftCorner<2, 2>())});
      factors.push_back({"start position", problem.AddResidualBlock(cost, nullptr, pose_of(0)), 2});
    }
  }

  // Visual odometry: the edges, or (bundle adjustment) the tracks they came from.
  if (bundle) {
    for (size_t m = 0; m < kept.size(); ++m) {
      double* x = point_of(m);
      for (const TrackObservation* o : kept[m]) {
        const Rigid3& mount = input.vehicle_from_camera[o->pair];
        auto* functor = new StereoTrackCost{
            input.rig.left, input.rig.right, input.rig.right_from_left.rotation, mount.rotation,
            input.rig.right_from_left.translation, mount.translation,
            Eigen::Vector4d(o->u_left_px, o->v_left_px, o->u_right_px, o->v_right_px), sigma_of(m)};
        auto* loss = new ceres::HuberLoss(options.bundle.huber_sigmas);
        track_factor.push_back(factors.size());
        track_obs.push_back({static_cast<int>(m), o->pair,
                             Eigen::Vector4d(o->u_left_px, o->v_left_px, o->u_right_px, o->v_right_px)});
        const std::string type = point_loop[m] >= 0 ? "loop reprojection" : "reprojection";
        if (refine_rig) {
          factors.push_back({type,
                             problem.AddResidualBlock(new ceres::AutoDiffCostFunction<StereoTrackCost, 4, 7, 3, 4, 3>(functor),
                                                      loss, pose_of(o->pair), x, rig_q, rig_t),
                             4});
        } else {
          factors.push_back(
              {type,
               problem.AddResidualBlock(new ceres::AutoDiffCostFunction<StereoTrackCost, 4, 7, 3>(functor), loss,
                                        pose_of(o->pair), x),
               4});
        }
      }
    }
    // A pair and the next are linked when an odometry track sees both.
    for (size_t m = 0; m < kept.size(); ++m) {
      if (point_loop[m] >= 0) continue;
      std::set<int> seen;
      for (const TrackObservation* o : kept[m]) seen.insert(o->pair);
      for (int k : seen) {
        if (seen.count(k + 1)) linked[k] = true;
      }
    }
  }
  for (const OdometryEdge& e : input.odometry) {
    if (e.status != EdgeStatus::kOk) continue;
    // With the bundle adjustment an edge stands in only where no track links its pairs.
    if (bundle && (e.to != e.from + 1 || linked[e.from])) continue;
    add_relative("visual odometry", e.from, e.to, input.vehicle_from_camera[e.from], input.vehicle_from_camera[e.to],
                 e.to_in_from, e.covariance, nullptr);
    if (e.to == e.from + 1) linked[e.from] = true;
  }
  // Camera-only surveys: a step that odometry lost is bridged weakly.
  if (!navigation && static_cast<int>(input.bridge_world_from_camera.size()) == n) {
    for (int k = 0; k + 1 < n; ++k) {
      if (linked[k]) continue;
      Matrix6d cov = Matrix6d::Zero();
      cov.diagonal() << 0.03, 0.03, 0.03, 0.25, 0.25, 0.25;  // 10 deg, 0.5 m
      add_relative("odometry bridge", k, k + 1, input.vehicle_from_camera[k], input.vehicle_from_camera[k + 1],
                   input.bridge_world_from_camera[k].Inverse() * input.bridge_world_from_camera[k + 1], cov, nullptr);
      linked[k] = true;
    }
  }
  for (int k = 0; k + 1 < n; ++k) {
    if (!linked[k]) {
      throw FormatError(source, fmt::format("pairs {} and {} are not connected (no navigation and no odometry edge)", k, k + 1));
    }
  }
  // Loop closures, each under its DCS weight (iteratively reweighted: the
  // DCS cost redescends, which a Ceres loss may not).
  // A loop whose points are in the bundle adjustment has no edge.
  std::vector<ceres::LossFunctionWrapper*> loop_loss;
  std::vector<size_t> loop_factor;
  std::vector<int> loop_rank;  // per loop edge: its rank among the accepted loops
  int accepted_loops = 0;
  for (size_t index = 0; index < input.loops.size(); ++index) {
    const LoopClosure& l = input.loops[index];
    if (!l.accepted) continue;
    ++accepted_loops;
    if (bundle && in_bundle(static_cast<int>(index))) {
      ++result.loops_in_bundle;
      continue;
    }
    loop_rank.push_back(accepted_loops - 1);
    loop_loss.push_back(new ceres::LossFunctionWrapper(nullptr, ceres::TAKE_OWNERSHIP));
    loop_factor.push_back(factors.size());
    add_relative("loop closure", l.from, l.to, input.vehicle_from_camera[l.from], input.vehicle_from_camera[l.to],
                 l.to_in_from, l.covariance, loop_loss.back());
  }
  if (!navigation) problem.SetParameterBlockConstant(pose_of(0));

  ceres::Solver::Options s;
  s.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  s.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  if (bundle) {
    // Points first (eliminated), then the poses.
    s.linear_solver_type = options.bundle.solver == "iterative_schur" ? ceres::ITERATIVE_SCHUR : ceres::SPARSE_SCHUR;
    s.preconditioner_type = ceres::SCHUR_JACOBI;
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (size_t m = 0; m < points.size() / 3; ++m) ordering->AddElementToGroup(point_of(m), 0);
    for (int k = 0; k < n; ++k) ordering->AddElementToGroup(pose_of(k), 1);
    if (navigation) ordering->AddElementToGroup(heading_bias, 1);
    if (refine_rig) {
      ordering->AddElementToGroup(rig_q, 1);
      ordering->AddElementToGroup(rig_t, 1);
    }
    s.linear_solver_ordering.reset(ordering);
  }
  s.num_threads = options.threads;
  s.max_num_iterations = options.max_iterations;
  s.function_tolerance = bundle ? 1e-8 : 1e-10;
  s.gradient_tolerance = 1e-14;
  s.parameter_tolerance = 1e-12;
  auto chi2_of = [&](const Factor& f) {
    double cost = 0;
    problem.EvaluateResidualBlock(f.id, false, &cost, nullptr, nullptr);
    return 2 * cost;
  };
  std::vector<double> weight(loop_loss.size(), 1.0);
  auto reweight = [&]() {
    double change = 0;
    for (size_t l = 0; l < loop_loss.size(); ++l) {
      const double e2 = chi2_of(factors[loop_factor[l]]);
      const double s_dcs = std::min(1.0, 2 * options.dcs_phi / (options.dcs_phi + e2));
      const double w = s_dcs * s_dcs;
      change = std::max(change, std::abs(w - weight[l]));
      weight[l] = w;
      loop_loss[l]->Reset(new ceres::ScaledLoss(nullptr, w, ceres::TAKE_OWNERSHIP), ceres::TAKE_OWNERSHIP);
    }
    return change;
  };
  const Timer t_solve;
  ceres::Solver::Summary summary;
  for (int round = 0; round < (loop_loss.empty() ? 1 : 20); ++round) {
    const double change = round > 0 ? reweight() : 1.0;
    if (change < 1e-3) break;
    ceres::Solve(s, &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    spdlog::debug("mission graph round {}: weights changed by {:.4f}, {} iterations, cost {:.6g}: {}", round, change,
                  summary.iterations.size(), summary.final_cost, summary.message);
  }
  if (bundle) {
    // Drop the observations that the first solution cannot explain, then solve again.
    std::vector<size_t> kept;
    std::vector<MissionGraphResult::PointObservation> kept_obs;
    int dropped = 0;
    for (size_t q = 0; q < track_factor.size(); ++q) {
      Factor& f = factors[track_factor[q]];
      if (chi2_of(f) > options.bundle.outlier_chi2) {
        problem.RemoveResidualBlock(f.id);
        f.id = nullptr;
        ++dropped;
      } else {
        kept.push_back(track_factor[q]);
        kept_obs.push_back(track_obs[q]);
      }
    }
    track_factor = kept;
    result.point_observations = kept_obs;
    result.observations_dropped += dropped;
    if (dropped > 0) {
      ceres::Solve(s, &problem, &summary);
      result.iterations += static_cast<int>(summary.iterations.size());
    }
    double sum2 = 0;
    for (size_t q = 0; q < track_factor.size(); ++q) {
      double r[4];
      double cost = 0;
      problem.EvaluateResidualBlock(factors[track_factor[q]].id, false, &cost, r, nullptr);
      const double sigma = sigma_of(result.point_observations[q].point);
      sum2 += (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]) * sigma * sigma / 2;  // per image
      result.reprojection_errors_px.push_back(sigma * std::max(std::hypot(r[0], r[1]), std::hypot(r[2], r[3])));
    }
    result.observations = static_cast<int>(track_factor.size());
    result.reprojection_rms_px = track_factor.empty() ? 0 : std::sqrt(sum2 / track_factor.size() / 2);
    for (size_t m = 0; m < points.size() / 3; ++m) result.points.emplace_back(point_of(m)[0], point_of(m)[1], point_of(m)[2]);
  }
  if (!loop_loss.empty()) reweight();
  result.termination = summary.message;
  result.solve_s = t_solve.ElapsedSeconds();
  if (summary.termination_type == ceres::FAILURE) throw Error(source + ": the pose graph did not converge: " + summary.message);

  // Loops in the bundle adjustment: weight 1, no edge chi-square.
  result.loop_weight.assign(accepted_loops, 1.0);
  result.loop_chi2.assign(accepted_loops, NAN);
  for (size_t l = 0; l < loop_loss.size(); ++l) {
    result.loop_weight[loop_rank[l]] = weight[l];
    result.loop_chi2[loop_rank[l]] = chi2_of(factors[loop_factor[l]]);
  }
  result.right_from_left = refine_rig ? LoadPose(rig_q) : input.rig.right_from_left;
  std::map<std::string, MissionGraphResult::FactorStatistics> stats;
  for (const Factor& f : factors) {
    if (f.id == nullptr) continue;  // dropped
    auto& st = stats[f.type];
    st.type = f.type;
    st.count += 1;
    st.dof += f.dof;
    st.chi2 += chi2_of(f);
  }
  for (const auto& [type, st] : stats) result.factors.push_back(st);

  result.world_from_vehicle.resize(n);
  for (int k = 0; k < n; ++k) result.world_from_vehicle[k] = LoadPose(pose_of(k));

  // Covariances (Ceres on SuiteSparse QR); the gauge pose's are zero.
  const Timer t_cov;
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  co.num_threads = options.threads;
  auto free = [&](int k) { return navigation || k != 0; };
  // Ceres' quaternion tangent turns by twice its norm: the rotation vector is 2 delta.
  Matrix6d scale = Matrix6d::Identity();
  scale.topLeftCorner<3, 3>() *= 2.0;
  auto compute = [&](const std::vector<std::pair<int, int>>& blocks, std::vector<Matrix6d>* out) {
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> wanted;
    for (const auto& [i, j] : blocks) {
      if (free(i) && free(j)) wanted.emplace_back(pose_of(i), pose_of(j));
    }
    if (!covariance.Compute(wanted, &problem)) {
      throw Error(source + ": the pose covariances cannot be computed (a pose is not constrained)");
    }
    for (const auto& [i, j] : blocks) {
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> tangent = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>::Zero();
      if (free(i) && free(j)) covariance.GetCovarianceBlockInTangentSpace(pose_of(i), pose_of(j), tangent.data());
      out->push_back(scale * tangent * scale);
    }
  };
  std::vector<std::pair<int, int>> diagonal;
  for (int k = 0; k < n; ++k) diagonal.emplace_back(k, k);
  compute(diagonal, &result.covariance);
  if (cross_pairs_of) {
    for (auto [i, j] : cross_pairs_of(result)) {
      if (i > j) std::swap(i, j);
      if (i != j && i >= 0 && j < n) result.cross_pairs.emplace_back(i, j);
    }
    std::sort(result.cross_pairs.begin(), result.cross_pairs.end());
    result.cross_pairs.erase(std::unique(result.cross_pairs.begin(), result.cross_pairs.end()), result.cross_pairs.end());
    if (!result.cross_pairs.empty()) compute(result.cross_pairs, &result.cross_covariance);
  }
  result.covariance_s = t_cov.ElapsedSeconds();
  spdlog::debug("mission graph: {} poses, {} factors, {} loops, {} iterations in {:.2f} s, covariances in {:.2f} s", n,
                factors.size(), loop_loss.size(), result.iterations, result.solve_s, result.covariance_s);
  return result;
}

MissionGraphInput LoadMissionGraphInput(const Workspace& workspace, bool with_loops, bool with_tracks) {
  const IngestFiles ingest = workspace.Ingest();
  MissionGraphInput in;
  in.priors = ReadPosePriors(ingest.PosePriors().string());
  const RigFile rig = ReadRigFile(ingest.Rig().string());
  in.pairs = ReadImageList(ingest.Images().string());
  in.rig = rig.stereo;
  if (in.pairs.size() != in.priors.size()) {
    throw FormatError(ingest.Images().string(), fmt::format("{} pairs but {} pose priors in {}", in.pairs.size(),
                                                            in.priors.size(), ingest.PosePriors().string()));
  }
  for (const ImagePair& p : in.pairs) in.vehicle_from_camera.push_back(p.VehicleFromCamera(rig.vehicle_from_camera));
  in.odometry = ReadOdometryEdges(workspace.Odometry().Edges().string());
  in.fixes = ReadFixes(ingest.Fixes().string());
  in.navigation = ReadPosePriors(ingest.Navigation().string());
  for (const TrajectoryRow& r : ReadTrajectoryCsv(workspace.Products().TrajectoryOdometry().string())) {
    in.bridge_world_from_camera.push_back(r.world_from_camera);
  }
  if (with_loops) in.loops = ReadLoopClosures(workspace.Products().Loops().string());
  if (with_tracks) {
    in.tracks = ReadFeatureTracks(workspace.Odometry().Tracks().string());
    if (with_loops) in.loop_tracks = ReadFeatureTracks(workspace.Loops().Tracks().string());
  }
  return in;
}

}  // namespace seamap
