#include "seamap/graph/mission_graph.h"

#include "graph/mission_costs.h"
#include "graph/mission_graph_points.h"
#include "graph/mission_graph_poses.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/Eigenvalues>

#include "seamap/core/error.h"
#include "seamap/core/options.h"
#include "seamap/core/timer.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/graph/marginals.h"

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

}  // namespace

Matrix6d DeadReckoningCovariance(const OptimizeOptions& options, const Rigid3& step) {
  const double s_t = std::max(options.dr_sigma_floor_m, options.dr_sigma_fraction * step.translation.norm());
  const double s_r = options.dr_heading_sigma_deg * kDeg;
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << s_r * s_r, s_r * s_r, s_r * s_r, s_t * s_t, s_t * s_t, s_t * s_t;
  return cov;
}

namespace {

// The mission graph in Ceres: the parameter buffer (never resized once the
// blocks are added: Ceres holds pointers into it), the problem and its
// factors in the order they are added (navigation, odometry, loops), the
// solve and the covariances.
class MissionGraph {
 public:
  // `parameters`: from StartParameters; the points join them here, then the pose (and rig) blocks are added.
  MissionGraph(const OptimizeOptions& options, const MissionGraphInput& input, const std::string& source, bool bundle,
               std::vector<double> parameters, TrackPoints points)
      : options_(options),
        input_(input),
        source_(source),
        n_(static_cast<int>(input.priors.size())),
        navigation_(input.priors.front().has_prior),
        bundle_(bundle),
        refine_rig_(bundle && options.bundle.refine_rig),
        parameters_(std::move(parameters)),
        points_(std::move(points)),
        problem_(ProblemOptions()),
        linked_(static_cast<size_t>(std::max(0, n_ - 1)), false) {
    parameters_.insert(parameters_.end(), points_.xyz.begin(), points_.xyz.end());
    for (int k = 0; k < n_; ++k) problem_.AddParameterBlock(PoseOf(k), 7, &pose_manifold_);
    if (refine_rig_) {
      problem_.AddParameterBlock(RigQ(), 4, &rig_rotation_);
      problem_.AddParameterBlock(RigT(), 3, &rig_direction_);
    }
  }

  // Navigation factors (with navigation only): the compass bias, each
  // pair's attitude and depth, the dead-reckoning increments, and the
  // position fixes.
  void AddNavigationFactors() {
    if (!navigation_) return;
    AddCompassBias();
    AddAttitudeAndDepth();
    AddDeadReckoning();
    // Without fixes nothing else holds the horizontal position: the first
    // pair's navigation prior does.
    if (AddPositionFixes() == 0) AddStartPosition();
  }

  // Visual odometry: the edges, or (bundle adjustment) the tracks they came
  // from; camera-only surveys' bridges where odometry lost a step. Throws
  // FormatError when two consecutive pairs are still not connected.
  void AddOdometryFactors() {
    if (bundle_) {
      AddTrackObservations();
      LinkTrackedPairs();
    }
    AddOdometryEdges();
    if (!navigation_ && static_cast<int>(input_.bridge_world_from_camera.size()) == n_) AddOdometryBridges();
    for (int k = 0; k + 1 < n_; ++k) {
      if (!linked_[k]) {
        throw FormatError(
            source_, fmt::format("pairs {} and {} are not connected (no navigation and no odometry edge)", k, k + 1));
      }
    }
  }

  // Loop closures, each under its DCS weight (iteratively reweighted: the
  // DCS cost redescends, which a Ceres loss may not). A loop whose points
  // are in the bundle adjustment has no edge (counted in
  // result->loops_in_bundle).
  void AddLoopFactors(MissionGraphResult* result) {
    for (size_t index = 0; index < input_.loops.size(); ++index) {
      const LoopClosure& l = input_.loops[index];
      if (!l.accepted) continue;
      ++accepted_loops_;
      if (bundle_ && points_.InBundle(static_cast<int>(index), options_.bundle.min_loop_points)) {
        ++result->loops_in_bundle;
        continue;
      }
      loop_rank_.push_back(accepted_loops_ - 1);
      loop_loss_.push_back(new ceres::LossFunctionWrapper(nullptr, ceres::TAKE_OWNERSHIP));
      loop_factor_.push_back(factors_.size());
      AddRelative("loop closure", l.from, l.to, input_.vehicle_from_camera[l.from], input_.vehicle_from_camera[l.to],
                  l.to_in_from, l.covariance, loop_loss_.back());
    }
  }

  // Solves (without navigation the first pose holds the gauge): rounds of
  // DCS reweighting, then (bundle adjustment) without the observations the
  // solution cannot explain. Sets result's iterations, bundle statistics,
  // termination and solve_s; throws Error when Ceres fails.
  void Solve(MissionGraphResult* result) {
    if (!navigation_) problem_.SetParameterBlockConstant(PoseOf(0));
    const ceres::Solver::Options s = SolverOptions();
    weight_.assign(loop_loss_.size(), 1.0);
    const Timer t_solve;
    ceres::Solver::Summary summary;
    for (int round = 0; round < (loop_loss_.empty() ? 1 : 20); ++round) {
      const double change = round > 0 ? Reweight() : 1.0;
      if (change < 1e-3) break;
      ceres::Solve(s, &problem_, &summary);
      result->iterations += static_cast<int>(summary.iterations.size());
      spdlog::debug("mission graph round {}: weights changed by {:.4f}, {} iterations, cost {:.6g}: {}", round, change,
                    summary.iterations.size(), summary.final_cost, summary.message);
    }
    if (bundle_) {
      DropOutliersAndResolve(s, &summary, result);
      BundleStatistics(result);
    }
    if (!loop_loss_.empty()) Reweight();
    result->termination = summary.message;
    result->solve_s = t_solve.ElapsedSeconds();
    if (summary.termination_type == ceres::FAILURE) {
      throw Error(source_ + ": the pose graph did not converge: " + summary.message);
    }
  }

  // The solution into *result: each accepted loop's weight and chi-square
  // (loops in the bundle adjustment: weight 1, no edge chi-square), the
  // rig, the chi-square per factor type, the poses.
  void CollectSolution(MissionGraphResult* result) {
    result->loop_weight.assign(accepted_loops_, 1.0);
    result->loop_chi2.assign(accepted_loops_, NAN);
    for (size_t l = 0; l < loop_loss_.size(); ++l) {
      result->loop_weight[loop_rank_[l]] = weight_[l];
      result->loop_chi2[loop_rank_[l]] = Chi2(factors_[loop_factor_[l]]);
    }
    result->right_from_left = refine_rig_ ? LoadPose(RigQ()) : input_.rig.right_from_left;
    std::map<std::string, MissionGraphResult::FactorStatistics> stats;
    for (const Factor& f : factors_) {
      if (f.id == nullptr) continue;  // dropped
      auto& st = stats[f.type];
      st.type = f.type;
      st.count += 1;
      st.dof += f.dof;
      st.chi2 += Chi2(f);
    }
    for (const auto& [type, st] : stats) result->factors.push_back(st);

    result->world_from_vehicle.resize(n_);
    for (int k = 0; k < n_; ++k) result->world_from_vehicle[k] = LoadPose(PoseOf(k));
  }

  // Covariances (MarginalCovariances): every pose's, then the cross
  // covariances of the pairs `cross_pairs_of` names (may be empty); the
  // gauge pose's are zero. Sets result's covariances, cross_pairs and
  // covariance_s; throws Error when a pose is not constrained.
  void RecoverCovariances(const CrossPairsOf& cross_pairs_of, MissionGraphResult* result) {
    const Timer t_cov;
    std::vector<std::pair<int, int>> diagonal;
    for (int k = 0; k < n_; ++k) diagonal.emplace_back(k, k);
    ComputeCovariances(diagonal, &result->covariance);
    if (cross_pairs_of) {
      for (auto [i, j] : cross_pairs_of(*result)) {
        if (i > j) std::swap(i, j);
        if (i != j && i >= 0 && j < n_) result->cross_pairs.emplace_back(i, j);
      }
      std::sort(result->cross_pairs.begin(), result->cross_pairs.end());
      result->cross_pairs.erase(std::unique(result->cross_pairs.begin(), result->cross_pairs.end()),
                                result->cross_pairs.end());
      if (!result->cross_pairs.empty()) ComputeCovariances(result->cross_pairs, &result->cross_covariance);
    }
    result->covariance_s = t_cov.ElapsedSeconds();
  }

  // The graph's size and timings (debug log).
  void LogSummary(const MissionGraphResult& result) const {
    spdlog::debug("mission graph: {} poses, {} factors, {} loops, {} iterations in {:.2f} s, covariances in {:.2f} s",
                  n_, factors_.size(), loop_loss_.size(), result.iterations, result.solve_s, result.covariance_s);
  }

 private:
  struct Factor {
    std::string type;
    ceres::ResidualBlockId id;
    int dof;
  };

  static ceres::Problem::Options ProblemOptions() {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return problem_options;
  }

  double* PoseOf(int k) { return &parameters_[7 * static_cast<size_t>(k)]; }
  double* HeadingBias() { return &parameters_[7 * static_cast<size_t>(n_)]; }
  double* RigQ() { return &parameters_[FirstPoint(n_) - 7]; }
  double* RigT() { return RigQ() + 4; }
  double* PointOf(size_t m) { return &parameters_[FirstPoint(n_) + 3 * m]; }
  double SigmaOf(size_t m) const {
    return points_.loop[m] >= 0 ? options_.bundle.loop_sigma_px : options_.bundle.sigma_px;
  }

  // A relative-pose factor between the left cameras of pairs i and j
  // (mounts mi, mj; identity for vehicle increments). Throws FormatError for
  // pairs that do not exist.
  void AddRelative(const std::string& type, int i, int j, const Rigid3& mi, const Rigid3& mj, const Rigid3& m,
                   const Matrix6d& cov, ceres::LossFunction* loss) {
    if (i < 0 || j < 0 || i >= n_ || j >= n_ || i == j) {
      throw FormatError(source_,
                        fmt::format("{} edge between pairs {} and {}: expected pairs 0..{}", type, i, j, n_ - 1));
    }
    factors_.push_back(
        {type, problem_.AddResidualBlock(RelativeCost::Create(mi, mj, m, cov), loss, PoseOf(i), PoseOf(j)), 6});
  }

  // The compass bias shared by every pair's heading (its prior: the
  // navigation's median heading sigma, which is mostly the bias's).
  void AddCompassBias() {
    std::vector<double> sigmas;
    for (const PosePrior& p : input_.priors) sigmas.push_back(std::sqrt(std::max(p.covariance(5, 5), 0.0)));
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    const double sigma_bias = std::max(sigmas[sigmas.size() / 2], 1e-4);
    problem_.AddParameterBlock(HeadingBias(), 1);
    factors_.push_back({"compass bias",
                        problem_.AddResidualBlock(new ceres::AutoDiffCostFunction<ScalarPriorCost, 1, 1>(
                                                      new ScalarPriorCost{sigma_bias}),
                                                  nullptr, HeadingBias()),
                        1});
  }

  // Each pair's absolute attitude and depth from its navigation prior.
  void AddAttitudeAndDepth() {
    for (int k = 0; k < n_; ++k) {
      const PosePrior& p = input_.priors[k];
      auto sigma = [&](int s, double floor) { return std::max(std::sqrt(std::max(p.covariance(s, s), 0.0)), floor); };
      auto* cost = new ceres::AutoDiffCostFunction<AttitudeDepthCost, 4, 7, 1>(new AttitudeDepthCost{
          p.position_ned_m.z(), p.rpy_rad[0], p.rpy_rad[1], p.rpy_rad[2], sigma(2, options_.depth_sigma_floor_m),
          sigma(3, options_.attitude_sigma_floor_deg * kDeg), sigma(4, options_.attitude_sigma_floor_deg * kDeg),
          options_.heading_sigma_floor_deg * kDeg});
      factors_.push_back(
          {"navigation attitude and depth", problem_.AddResidualBlock(cost, nullptr, PoseOf(k), HeadingBias()), 4});
    }
  }

  // The dead-reckoning increments between consecutive pairs' priors.
  void AddDeadReckoning() {
    const Rigid3 identity;
    for (int k = 0; k + 1 < n_; ++k) {
      const Rigid3 a = input_.priors[k].WorldFromVehicle(), b = input_.priors[k + 1].WorldFromVehicle();
      const Rigid3 step = a.Inverse() * b;
      AddRelative("dead reckoning", k, k + 1, identity, identity, step, DeadReckoningCovariance(options_, step),
                  nullptr);
      linked_[k] = true;
    }
  }

  // The accepted position fixes (with use_fixes and a navigation), each at
  // the pair nearest in time (within a minute of the pairs); returns how
  // many.
  int AddPositionFixes() {
    int fixes_used = 0;
    std::vector<double> times(n_);
    for (int k = 0; k < n_; ++k) times[k] = input_.priors[k].time_s;
    if (!options_.use_fixes || input_.navigation.empty()) return fixes_used;
    for (const PositionFix& f : input_.fixes) {
      if (!f.accepted) continue;
      if (f.time_s < times.front() - 60 || f.time_s > times.back() + 60) continue;
      const int k = static_cast<int>(std::min_element(times.begin(), times.end(),
                                                      [&](double a, double b) {
                                                        return std::abs(a - f.time_s) < std::abs(b - f.time_s);
                                                      }) -
                                     times.begin());
      const Eigen::Vector3d offset =
          NavigationAt(input_.navigation, f.time_s) - NavigationAt(input_.navigation, times[k]);
      // The offset is dead reckoning over the gap: its error adds to the fix's.
      const double s_dr = options_.dr_sigma_fraction * offset.head<2>().norm();
      const double s2 = f.sigma_h_m * f.sigma_h_m + s_dr * s_dr;
      auto* cost = new ceres::AutoDiffCostFunction<HorizontalCost, 2, 7>(new HorizontalCost{
          f.position_ned_m.head<2>(), offset.head<2>(), Whitening2(Eigen::Matrix2d::Identity() * s2)});
      factors_.push_back({"position fix", problem_.AddResidualBlock(cost, nullptr, PoseOf(k)), 2});
      ++fixes_used;
    }
    return fixes_used;
  }

  // The first pair's horizontal position from its navigation prior.
  void AddStartPosition() {
    const PosePrior& p = input_.priors.front();
    auto* cost = new ceres::AutoDiffCostFunction<HorizontalCost, 2, 7>(new HorizontalCost{
        p.position_ned_m.head<2>(), Eigen::Vector2d::Zero(), Whitening2(p.covariance.topLeftCorner<2, 2>())});
    factors_.push_back({"start position", problem_.AddResidualBlock(cost, nullptr, PoseOf(0)), 2});
  }

  // Every point's stereo observations, point by point.
  void AddTrackObservations() {
    for (size_t m = 0; m < points_.kept.size(); ++m) {
      for (const TrackObservation* o : points_.kept[m]) AddTrackObservation(m, *o);
    }
  }

  // Point m's stereo observation o (under a Huber loss), with the rig's
  // blocks when it is refined; its factor and observation are recorded for
  // the outlier check.
  void AddTrackObservation(size_t m, const TrackObservation& o) {
    double* x = PointOf(m);
    const Rigid3& mount = input_.vehicle_from_camera[o.pair];
    auto* functor = new StereoTrackCost{
        input_.rig.left, input_.rig.right, input_.rig.right_from_left.rotation, mount.rotation,
        input_.rig.right_from_left.translation, mount.translation,
        Eigen::Vector4d(o.u_left_px, o.v_left_px, o.u_right_px, o.v_right_px), SigmaOf(m)};
    auto* loss = new ceres::HuberLoss(options_.bundle.huber_sigmas);
    track_factor_.push_back(factors_.size());
    track_obs_.push_back(
        {static_cast<int>(m), o.pair, Eigen::Vector4d(o.u_left_px, o.v_left_px, o.u_right_px, o.v_right_px)});
    const std::string type = points_.loop[m] >= 0 ? "loop reprojection" : "reprojection";
    if (refine_rig_) {
      factors_.push_back(
          {type,
           problem_.AddResidualBlock(new ceres::AutoDiffCostFunction<StereoTrackCost, 4, 7, 3, 4, 3>(functor), loss,
                                     PoseOf(o.pair), x, RigQ(), RigT()),
           4});
    } else {
      factors_.push_back(
          {type,
           problem_.AddResidualBlock(new ceres::AutoDiffCostFunction<StereoTrackCost, 4, 7, 3>(functor), loss,
                                     PoseOf(o.pair), x),
           4});
    }
  }

  // A pair and the next are linked when an odometry track sees both.
  void LinkTrackedPairs() {
    for (size_t m = 0; m < points_.kept.size(); ++m) {
      if (points_.loop[m] >= 0) continue;
      std::set<int> seen;
      for (const TrackObservation* o : points_.kept[m]) seen.insert(o->pair);
      for (int k : seen) {
        if (seen.count(k + 1)) linked_[k] = true;
      }
    }
  }

  // The odometry's ok edges; with the bundle adjustment an edge stands in
  // only where no track links its pairs.
  void AddOdometryEdges() {
    for (const OdometryEdge& e : input_.odometry) {
      if (e.status != EdgeStatus::kOk) continue;
      if (bundle_ && (e.to != e.from + 1 || linked_[e.from])) continue;
      AddRelative("visual odometry", e.from, e.to, input_.vehicle_from_camera[e.from], input_.vehicle_from_camera[e.to],
                  e.to_in_from, e.covariance, nullptr);
      if (e.to == e.from + 1) linked_[e.from] = true;
    }
  }

  // Camera-only surveys: a step that odometry lost is bridged weakly.
  void AddOdometryBridges() {
    for (int k = 0; k + 1 < n_; ++k) {
      if (linked_[k]) continue;
      Matrix6d cov = Matrix6d::Zero();
      cov.diagonal() << 0.03, 0.03, 0.03, 0.25, 0.25, 0.25;  // 10 deg, 0.5 m
      AddRelative("odometry bridge", k, k + 1, input_.vehicle_from_camera[k], input_.vehicle_from_camera[k + 1],
                  input_.bridge_world_from_camera[k].Inverse() * input_.bridge_world_from_camera[k + 1], cov, nullptr);
      linked_[k] = true;
    }
  }

  // The solver: CHOLMOD on the normal equations, or (bundle adjustment) the
  // Schur complement.
  ceres::Solver::Options SolverOptions() {
    ceres::Solver::Options s;
    s.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    s.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    if (bundle_) {
      // Points first (eliminated), then the poses.
      s.linear_solver_type = options_.bundle.solver == "iterative_schur" ? ceres::ITERATIVE_SCHUR : ceres::SPARSE_SCHUR;
      s.preconditioner_type = ceres::SCHUR_JACOBI;
      auto* ordering = new ceres::ParameterBlockOrdering;
      for (size_t m = 0; m < points_.xyz.size() / 3; ++m) ordering->AddElementToGroup(PointOf(m), 0);
      for (int k = 0; k < n_; ++k) ordering->AddElementToGroup(PoseOf(k), 1);
      if (navigation_) ordering->AddElementToGroup(HeadingBias(), 1);
      if (refine_rig_) {
        ordering->AddElementToGroup(RigQ(), 1);
        ordering->AddElementToGroup(RigT(), 1);
      }
      s.linear_solver_ordering.reset(ordering);
    }
    s.num_threads = options_.threads;
    s.max_num_iterations = options_.max_iterations;
    s.function_tolerance = bundle_ ? 1e-8 : 1e-10;
    s.gradient_tolerance = 1e-14;
    s.parameter_tolerance = 1e-12;
    return s;
  }

  // A factor's chi-square at the current parameters (its loss included).
  double Chi2(const Factor& f) const {
    double cost = 0;
    problem_.EvaluateResidualBlock(f.id, false, &cost, nullptr, nullptr);
    return 2 * cost;
  }

  // Each loop edge's DCS weight s^2 from its chi-square; returns the largest
  // change of a weight.
  double Reweight() {
    double change = 0;
    for (size_t l = 0; l < loop_loss_.size(); ++l) {
      const double e2 = Chi2(factors_[loop_factor_[l]]);
      const double s_dcs = std::min(1.0, 2 * options_.dcs_phi / (options_.dcs_phi + e2));
      const double w = s_dcs * s_dcs;
      change = std::max(change, std::abs(w - weight_[l]));
      weight_[l] = w;
      loop_loss_[l]->Reset(new ceres::ScaledLoss(nullptr, w, ceres::TAKE_OWNERSHIP), ceres::TAKE_OWNERSHIP);
    }
    return change;
  }

  // Drop the observations that the first solution cannot explain, then
  // solve again (if any was dropped).
  void DropOutliersAndResolve(const ceres::Solver::Options& s, ceres::Solver::Summary* summary,
                              MissionGraphResult* result) {
    std::vector<size_t> kept;
    std::vector<MissionGraphResult::PointObservation> kept_obs;
    int dropped = 0;
    for (size_t q = 0; q < track_factor_.size(); ++q) {
      Factor& f = factors_[track_factor_[q]];
      if (Chi2(f) > options_.bundle.outlier_chi2) {
        problem_.RemoveResidualBlock(f.id);
        f.id = nullptr;
        ++dropped;
      } else {
        kept.push_back(track_factor_[q]);
        kept_obs.push_back(track_obs_[q]);
      }
    }
    track_factor_ = kept;
    result->point_observations = kept_obs;
    result->observations_dropped += dropped;
    if (dropped > 0) {
      ceres::Solve(s, &problem_, summary);
      result->iterations += static_cast<int>(summary->iterations.size());
    }
  }

  // The kept observations' reprojection errors and RMS, and the points.
  void BundleStatistics(MissionGraphResult* result) {
    double sum2 = 0;
    for (size_t q = 0; q < track_factor_.size(); ++q) {
      double r[4];
      double cost = 0;
      problem_.EvaluateResidualBlock(factors_[track_factor_[q]].id, false, &cost, r, nullptr);
      const double sigma = SigmaOf(result->point_observations[q].point);
      sum2 += (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]) * sigma * sigma / 2;  // per image
      result->reprojection_errors_px.push_back(sigma * std::max(std::hypot(r[0], r[1]), std::hypot(r[2], r[3])));
    }
    result->observations = static_cast<int>(track_factor_.size());
    result->reprojection_rms_px = track_factor_.empty() ? 0 : std::sqrt(sum2 / track_factor_.size() / 2);
    for (size_t m = 0; m < points_.xyz.size() / 3; ++m) {
      result->points.emplace_back(PointOf(m)[0], PointOf(m)[1], PointOf(m)[2]);
    }
  }

  bool IsFree(int k) const { return navigation_ || k != 0; }

  // The covariances of the pose blocks (i, j) into *out, in order (zero
  // where a pose is the gauge), over (r, t): the points Schur-complemented
  // out, the rest inverted on its sparse factor's pattern; Ceres'
  // quaternion tangent turns by twice its norm, so the rotation vector is 2 delta.
  void ComputeCovariances(const std::vector<std::pair<int, int>>& blocks, std::vector<Matrix6d>* out) {
    Matrix6d scale = Matrix6d::Identity();
    scale.topLeftCorner<3, 3>() *= 2.0;
    std::vector<std::pair<const double*, const double*>> wanted;
    for (const auto& [i, j] : blocks) wanted.emplace_back(PoseOf(i), PoseOf(j));
    const double* points = parameters_.data() + FirstPoint(n_);
    const double* end = parameters_.data() + parameters_.size();
    const std::vector<Eigen::MatrixXd> tangent = MarginalCovariances(
        problem_, [&](const double* block) { return block >= points && block < end; }, wanted, source_);
    for (size_t k = 0; k < blocks.size(); ++k) {
      const bool free = IsFree(blocks[k].first) && IsFree(blocks[k].second);
      out->push_back(free ? Matrix6d(scale * tangent[k] * scale) : Matrix6d::Zero());
    }
  }

  const OptimizeOptions& options_;
  const MissionGraphInput& input_;
  const std::string& source_;
  const int n_;
  const bool navigation_, bundle_, refine_rig_;
  std::vector<double> parameters_;
  const TrackPoints points_;
  ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>> pose_manifold_;
  ceres::EigenQuaternionManifold rig_rotation_;
  ceres::SphereManifold<3> rig_direction_;
  ceres::Problem problem_;
  std::vector<Factor> factors_;
  std::vector<bool> linked_;  // pair k and k+1 connected
  std::vector<size_t> track_factor_;  // factors_ index of each observation's block
  std::vector<MissionGraphResult::PointObservation> track_obs_;  // the observation of each
  std::vector<ceres::LossFunctionWrapper*> loop_loss_;  // per loop edge (owned by problem_)
  std::vector<size_t> loop_factor_;  // per loop edge: its factors_ index
  std::vector<int> loop_rank_;  // per loop edge: its rank among the accepted loops
  std::vector<double> weight_;  // per loop edge: its DCS weight
  int accepted_loops_ = 0;
};

}  // namespace

MissionGraphResult OptimizeMissionGraph(const OptimizeOptions& options, const MissionGraphInput& input,
                                        const std::vector<Rigid3>& initial, const CrossPairsOf& cross_pairs_of,
                                        const std::string& source) {
  const int n = static_cast<int>(input.priors.size());
  if (n == 0) throw FormatError(source, "no image pairs: nothing to optimise");
  if (static_cast<int>(input.vehicle_from_camera.size()) != n) {
    throw Error(source + ": one camera mount per pair expected");
  }
  const bool navigation = input.priors.front().has_prior;
  std::vector<double> parameters = StartParameters(input, initial, n, navigation);

  const bool bundle = options.bundle.enabled && !input.tracks.empty();
  MissionGraphResult result;
  TrackPoints points;
  if (bundle) TriangulateTracks(options, input, parameters, source, &points, &result);
  KeepLoopPoints(options.bundle, &points, &result);

  MissionGraph graph(options, input, source, bundle, std::move(parameters), std::move(points));
  graph.AddNavigationFactors();
  graph.AddOdometryFactors();
  graph.AddLoopFactors(&result);
  graph.Solve(&result);
  graph.CollectSolution(&result);
  graph.RecoverCovariances(cross_pairs_of, &result);
  graph.LogSummary(result);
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
