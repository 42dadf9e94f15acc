#include "seamap/graph/pose_graph.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <unordered_map>

#include <ceres/ceres.h>
#include <ceres/product_manifold.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/graph/marginals.h"
#include "graph/pose_graph_costs.h"

namespace seamap {

const OptionTable& PoseGraphOptions::Table() {
  static const OptionTable table = OptionTable(
      "optimize_graph", "pose-graph optimisation: chordal initialisation, then Levenberg-Marquardt", {
      {"objective", &PoseGraphOptions::objective, "", Choices{"sesync", "full"}, "sesync",
       "the objective refined: sesync (SE-Sync's maximum-likelihood objective, isotropic weights) or full (g2o's "
       "chi-square, full information matrices)"},
      {"initialization", &PoseGraphOptions::initialization, "", Choices{"chordal", "given"}, "chordal",
       "chordal (global, from the measurements alone) or given (the file's vertices; chained along edges where "
       "absent)"},
      {"max_iterations", &PoseGraphOptions::max_iterations, "", Range::AtLeast(0), 100,
       "Levenberg-Marquardt iterations at most"},
      {"function_tolerance", &PoseGraphOptions::function_tolerance, "", Range::Above(0), 1e-4,
       "an iteration that lowers the objective by less than this fraction ends the refinement (on the SE-Sync "
       "benchmarks the result is then within 0.03 % of the certified optimum)"},
      {"threads", &PoseGraphOptions::threads, "", Range::AtLeast(1), 1, "threads for Ceres"},
      {"robust", &PoseGraphOptions::robust, "", Choices{"none", "dcs"}, "none",
       "none, or dcs: dynamic covariance scaling (Agarwal et al. 2013), so that a wrong edge (a false loop closure) "
       "cannot bend the graph: an edge whose cost e2 exceeds phi is scaled by s^2, s = 2 phi / (phi + e2), by "
       "iteratively reweighted rounds of the refinement; the chordal initialisation is reweighted the same way"},
      {"dcs_phi", &PoseGraphOptions::dcs_phi, "", Range::Above(0).OrZero("10 times the median edge cost"), 0.0,
       "dcs: phi, the edge cost above which an edge is scaled down (graphs weight their edges on any scale)"},
  });
  return table;
}

PoseGraphOptions::PoseGraphOptions() { Table().SetDefaults(this); }
bool PoseGraphOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

using namespace pose_graph;  // the cost functors

// The DCS weight s^2 of an edge with cost e2, s = min(1, 2 phi / (phi + e2)).
double DcsWeight(double phi, double e2) {
  const double s = std::min(1.0, 2.0 * phi / (phi + e2));
  return s * s;
}

// DCS's phi: the option's, else 10 times the median edge cost (a robust
// scale: the edges' information may be on any scale).
double DcsPhi(const PoseGraphOptions& o, std::vector<double> costs) {
  if (o.dcs_phi > 0 || costs.empty()) return o.dcs_phi > 0 ? o.dcs_phi : 1.0;
  std::nth_element(costs.begin(), costs.begin() + costs.size() / 2, costs.end());
  return std::max(1e-300, 10.0 * costs[costs.size() / 2]);
}

// SE-Sync's isotropic weights from a g2o information matrix.
void SeSyncWeights(const PoseGraphEdge& e, int dimension, double* kappa, double* tau) {
  if (dimension == 2) {
    *kappa = e.information(2, 2);
    *tau = 2.0 / e.information.topLeftCorner<2, 2>().inverse().trace();
  } else {
    *tau = 3.0 / e.information.topLeftCorner<3, 3>().inverse().trace();
    *kappa = 3.0 / (2.0 * e.information.bottomRightCorner<3, 3>().inverse().trace());
  }
}

double PlanarAngle(const Eigen::Matrix3d& r) { return std::atan2(r(1, 0), r(0, 0)); }

// The upper Cholesky factor U (U^T U = information) of a positive definite
// matrix; a matrix that is not positive definite is first repaired by
// clamping its eigenvalues to a small fraction of the largest.
template <int N>
Eigen::Matrix<double, N, N> SqrtInformation(const Eigen::Matrix<double, N, N>& information, bool* repaired) {
  Eigen::Matrix<double, N, N> a = 0.5 * (information + information.transpose());
  Eigen::LLT<Eigen::Matrix<double, N, N>> llt(a);
  *repaired = llt.info() != Eigen::Success;
  if (*repaired) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(a);
    const double floor = std::max(1e-9, 1e-6 * eig.eigenvalues().cwiseAbs().maxCoeff());
    a = eig.eigenvectors() * eig.eigenvalues().cwiseMax(floor).asDiagonal() * eig.eigenvectors().transpose();
    llt.compute(a);
  }
  return llt.matrixU();
}

// The graph with dense vertex indices.
struct Indexed {
  std::vector<int64_t> ids;                    // index -> id
  std::unordered_map<int64_t, int> index_of;   // id -> index
  std::vector<Rigid3> poses;
  std::vector<bool> has_pose;
  std::vector<std::pair<int, int>> ends;       // per edge
};

Indexed IndexGraph(const PoseGraph& g) {
  Indexed x;
  auto add = [&](int64_t id) {
    auto [it, fresh] = x.index_of.emplace(id, static_cast<int>(x.ids.size()));
    if (fresh) {
      x.ids.push_back(id);
      x.poses.emplace_back();
      x.has_pose.push_back(false);
    }
    return it->second;
  };
  for (const PoseGraphVertex& v : g.vertices) {
    const int k = add(v.id);
    x.poses[k] = v.pose;
    x.has_pose[k] = true;
  }
  for (const PoseGraphEdge& e : g.edges) {
    const int from = add(e.from);  // in this order: the first vertex named is index 0
    const int to = add(e.to);
    x.ends.emplace_back(from, to);
  }
  return x;
}

void ConfigureSolver(const PoseGraphOptions& o, ceres::Solver::Options* s) {
  s->linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  s->sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  s->num_threads = o.threads;
  s->logging_type = ceres::SILENT;
}

// Solves a linear least-squares problem built in Ceres (one Gauss-Newton step
// is exact): the trust region so wide that the damping vanishes.
void SolveLinear(const PoseGraphOptions& o, ceres::Problem* problem) {
  ceres::Solver::Options s;
  ConfigureSolver(o, &s);
  s.max_num_iterations = 1;
  s.initial_trust_region_radius = 1e16;
  s.min_lm_diagonal = 1e-32;
  ceres::Solver::Summary summary;
  ceres::Solve(s, problem, &summary);
}

// Chordal initialisation of every pose (the anchors at their given poses).
template <int D>
void Chordal(const PoseGraphOptions& o, const PoseGraph& g, const std::vector<int>& anchors, Indexed* x) {
  const size_t n = x->ids.size();
  using MatD = Eigen::Matrix<double, D, D>;
  auto rotation_of = [](const Rigid3& p) -> MatD {
    const Eigen::Matrix3d r = p.RotationMatrix();
    if constexpr (D == 2) {
      return r.topLeftCorner<2, 2>();
    } else {
      return r;
    }
  };
  // rows[k][a]: row a of pose k's matrix.
  std::vector<std::array<std::array<double, D>, D>> rows(n);
  for (size_t k = 0; k < n; ++k) {
    const MatD m = x->has_pose[k] ? rotation_of(x->poses[k]) : MatD::Identity();
    for (int a = 0; a < D; ++a)
      for (int b = 0; b < D; ++b) rows[k][a][b] = m(a, b);
  }
  std::vector<double> kappa(g.edges.size()), tau(g.edges.size());
  for (size_t e = 0; e < g.edges.size(); ++e) SeSyncWeights(g.edges[e], D, &kappa[e], &tau[e]);
  // Robust: a few rounds, each edge weighted by its DCS weight at the previous
  // round's rotations (then the same for the translations).
  const int rounds = o.robust == "dcs" ? 4 : 1;
  std::vector<double> weight(g.edges.size(), 1.0);
  double phi = 1.0;
  std::vector<MatD> rotations(n);
  std::vector<double> rotation_e2(g.edges.size());  // dcs: each edge's rotation cost at the final rotations
  for (int round = 0; round < rounds; ++round) {
    for (int a = 0; a < D; ++a) {
      ceres::Problem problem;
      for (size_t e = 0; e < g.edges.size(); ++e) {
        const auto [i, j] = x->ends[e];
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ChordalRowCost<D>, D, D, D>(new ChordalRowCost<D>{
                                     rotation_of(g.edges[e].to_in_from), std::sqrt(std::abs(kappa[e]) * weight[e])}),
                                 nullptr, rows[i][a].data(), rows[j][a].data());
      }
      for (int anchor : anchors) problem.SetParameterBlockConstant(rows[anchor][a].data());
      SolveLinear(o, &problem);
    }
    // Onto the rotations: the nearest rotation matrix (SVD).
    for (size_t k = 0; k < n; ++k) {
      MatD m;
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) m(a, b) = rows[k][a][b];
      Eigen::JacobiSVD<MatD> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
      MatD s = MatD::Identity();
      s(D - 1, D - 1) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
      rotations[k] = svd.matrixU() * s * svd.matrixV().transpose();
    }
    if (rounds == 1) break;
    for (size_t e = 0; e < g.edges.size(); ++e) {
      const auto [i, j] = x->ends[e];
      rotation_e2[e] = std::abs(kappa[e]) * (rotations[j] - rotations[i] * rotation_of(g.edges[e].to_in_from)).squaredNorm();
    }
    if (round == 0) phi = DcsPhi(o, rotation_e2);
    for (size_t e = 0; e < g.edges.size(); ++e) weight[e] = DcsWeight(phi, rotation_e2[e]);
  }
  std::vector<std::array<double, D>> t(n);
  for (size_t k = 0; k < n; ++k) {
    for (int a = 0; a < D; ++a) t[k][a] = x->has_pose[k] ? x->poses[k].translation[a] : 0.0;
  }
  for (int round = 0; round < rounds; ++round) {
    ceres::Problem problem;
    for (size_t e = 0; e < g.edges.size(); ++e) {
      const auto [i, j] = x->ends[e];
      const Eigen::Matrix<double, D, 1> tij = g.edges[e].to_in_from.translation.template head<D>();
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TranslationCost<D>, D, D, D>(
                                   new TranslationCost<D>{rotations[i] * tij, std::sqrt(std::abs(tau[e]) * weight[e])}),
                               nullptr, t[i].data(), t[j].data());
    }
    for (int a : anchors) problem.SetParameterBlockConstant(t[a].data());
    SolveLinear(o, &problem);
    if (rounds == 1) break;
    std::vector<double> e2(g.edges.size());
    for (size_t e = 0; e < g.edges.size(); ++e) {
      const auto [i, j] = x->ends[e];
      const Eigen::Matrix<double, D, 1> tij = g.edges[e].to_in_from.translation.template head<D>();
      const Eigen::Matrix<double, D, 1> d = Eigen::Map<const Eigen::Matrix<double, D, 1>>(t[j].data()) -
                                            Eigen::Map<const Eigen::Matrix<double, D, 1>>(t[i].data()) -
                                            rotations[i] * tij;
      e2[e] = rotation_e2[e] + std::abs(tau[e]) * d.squaredNorm();
    }
    if (round == 0) phi = DcsPhi(o, e2);
    for (size_t e = 0; e < g.edges.size(); ++e) weight[e] = DcsWeight(phi, e2[e]);
  }
  for (size_t k = 0; k < n; ++k) {
    Eigen::Matrix3d r3 = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t3 = Eigen::Vector3d::Zero();
    r3.topLeftCorner<D, D>() = rotations[k];
    for (int a = 0; a < D; ++a) t3[a] = t[k][a];
    x->poses[k] = Rigid3(r3, t3);
    x->has_pose[k] = true;
  }
}

// Poses the file lacks, chained along the edges from those it has.
void Chain(const PoseGraph& g, int root, Indexed* x) {
  std::vector<std::vector<std::pair<int, int>>> adjacent(x->ids.size());  // (edge, other end)
  for (size_t e = 0; e < g.edges.size(); ++e) {
    adjacent[x->ends[e].first].emplace_back(static_cast<int>(e), x->ends[e].second);
    adjacent[x->ends[e].second].emplace_back(static_cast<int>(e), x->ends[e].first);
  }
  std::vector<bool> seen(x->ids.size(), false);
  std::deque<int> queue;
  if (!x->has_pose[root]) {
    x->poses[root] = Rigid3::Identity();
    x->has_pose[root] = true;
  }
  queue.push_back(root);
  seen[root] = true;
  while (!queue.empty()) {
    const int k = queue.front();
    queue.pop_front();
    for (const auto& [e, other] : adjacent[k]) {
      if (seen[other]) continue;
      seen[other] = true;
      if (!x->has_pose[other]) {
        const Rigid3& m = g.edges[e].to_in_from;
        x->poses[other] = x->ends[e].first == k ? x->poses[k] * m : x->poses[k] * m.Inverse();
        x->has_pose[other] = true;
      }
      queue.push_back(other);
    }
  }
}

double Objective(const PoseGraph& g, const Indexed& x, bool full, int* repaired) {
  double f = 0;
  for (size_t e = 0; e < g.edges.size(); ++e) {
    const PoseGraphEdge& edge = g.edges[e];
    const Rigid3& pi = x.poses[x.ends[e].first];
    const Rigid3& pj = x.poses[x.ends[e].second];
    if (full) {
      const Rigid3 delta = edge.to_in_from.Inverse() * (pi.Inverse() * pj);
      bool bad = false;
      if (g.dimension == 2) {
        const Eigen::Vector3d err(delta.translation.x(), delta.translation.y(), PlanarAngle(delta.RotationMatrix()));
        const Eigen::Matrix3d u = SqrtInformation<3>(edge.information.topLeftCorner<3, 3>(), &bad);
        f += (u * err).squaredNorm();
      } else {
        Eigen::Quaterniond q = delta.rotation;
        if (q.w() < 0) q.coeffs() = -q.coeffs();
        Eigen::Matrix<double, 6, 1> err;
        err << delta.translation, q.vec();
        const Eigen::Matrix<double, 6, 6> u = SqrtInformation<6>(edge.information, &bad);
        f += (u * err).squaredNorm();
      }
      if (bad && repaired != nullptr) ++*repaired;
    } else {
      double kappa = 0, tau = 0;
      SeSyncWeights(edge, g.dimension, &kappa, &tau);
      const Eigen::Matrix3d ri = pi.RotationMatrix(), rj = pj.RotationMatrix();
      const Eigen::Matrix3d rij = edge.to_in_from.RotationMatrix();
      const int d = g.dimension;
      const Eigen::MatrixXd er = rj.topLeftCorner(d, d) - ri.topLeftCorner(d, d) * rij.topLeftCorner(d, d);
      const Eigen::VectorXd et = (pj.translation - pi.translation - ri * edge.to_in_from.translation).head(d);
      f += kappa * er.squaredNorm() + tau * et.squaredNorm();
    }
  }
  return f;
}

Indexed Completed(const PoseGraph& g) {
  Indexed x = IndexGraph(g);
  if (!x.ids.empty()) Chain(g, 0, &x);
  return x;
}

// The gauge: the indices of the FIX vertices, else vertex 0's. Throws
// InputError (naming `source`) for a FIX of no vertex.
std::vector<int> Anchors(const PoseGraph& g, const Indexed& x, const std::string& source) {
  std::vector<int> anchors;
  for (int64_t id : g.fixed) {
    const auto it = x.index_of.find(id);
    if (it == x.index_of.end()) throw InputError(source, 0, fmt::format("FIX {}: no such vertex", id));
    anchors.push_back(it->second);
  }
  if (anchors.empty()) anchors.push_back(0);
  return anchors;
}

// The refinement's cost of one edge (SE-Sync's objective, or the `full` one
// with the edge's information), over the 2-D blocks (angle, translation) of
// both ends or the 3-D 7-vectors (q x y z w, t) of both ends.
ceres::CostFunction* EdgeCost(const PoseGraphEdge& edge, int d, bool full) {
  if (d == 2) {
    const double theta = PlanarAngle(edge.to_in_from.RotationMatrix());
    const Eigen::Vector2d t = edge.to_in_from.translation.head<2>();
    if (full) {
      bool bad = false;
      return new ceres::AutoDiffCostFunction<Full2Cost, 3, 1, 2, 1, 2>(
          new Full2Cost{theta, t, SqrtInformation<3>(edge.information.topLeftCorner<3, 3>(), &bad)});
    }
    double kappa = 0, tau = 0;
    SeSyncWeights(edge, 2, &kappa, &tau);
    return new ceres::AutoDiffCostFunction<SeSync2Cost, 6, 1, 2, 1, 2>(
        new SeSync2Cost{theta, t, std::sqrt(std::abs(kappa)), std::sqrt(std::abs(tau))});
  }
  if (full) {
    bool bad = false;
    return new ceres::AutoDiffCostFunction<OnPoses<Full3Cost>, 6, 7, 7>(new OnPoses<Full3Cost>{
        Full3Cost{edge.to_in_from.rotation, edge.to_in_from.translation, SqrtInformation<6>(edge.information, &bad)}});
  }
  double kappa = 0, tau = 0;
  SeSyncWeights(edge, 3, &kappa, &tau);
  return new ceres::AutoDiffCostFunction<OnPoses<SeSync3Cost>, 12, 7, 7>(
      new OnPoses<SeSync3Cost>{SeSync3Cost{edge.to_in_from.RotationMatrix(), edge.to_in_from.translation,
                                           std::sqrt(std::abs(kappa)), std::sqrt(std::abs(tau))}});
}

// The refinement of the initialised poses in Ceres: the parameter blocks
// (2-D: an angle and a translation per pose; 3-D: a 7-vector q x y z w, t),
// one residual block per edge (in edge order), the anchors held constant.
// Ceres holds pointers into the parameter vectors: they are sized once, in
// the constructor, and the object is neither copied nor moved.
class Refinement {
 public:
  Refinement(const PoseGraphOptions& options, const PoseGraph& g, const Indexed& x, const std::vector<int>& anchors)
      : options_(options), d_(g.dimension), n_(x.ids.size()), problem_(ProblemOptions()) {
    InitParameters(x);
    AddResidualBlocks(g, x);
    SetManifoldsAndAnchors(anchors);
  }
  Refinement(const Refinement&) = delete;
  Refinement& operator=(const Refinement&) = delete;

  // The solve (under dcs, rounds of iteratively reweighted least squares);
  // adds to the summary's iterations, sets its downweighted edges and
  // termination.
  void Solve(const PoseGraph& g, PoseGraphSummary* summary);
  // The marginal covariance of every free pose at the optimum into
  // summary->covariances (the anchors' zero). Throws Error (naming `source`)
  // when the information matrix is rank deficient.
  void Covariances(const std::vector<int>& anchors, const std::string& source, PoseGraphSummary* summary);
  // The parameters back into x->poses.
  void Poses(Indexed* x) const;

 private:
  static ceres::Problem::Options ProblemOptions() {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return problem_options;
  }
  void InitParameters(const Indexed& x);
  void AddResidualBlocks(const PoseGraph& g, const Indexed& x);
  void SetManifoldsAndAnchors(const std::vector<int>& anchors);
  // dcs: an edge's loss, a constant weight reset between rounds (null without dcs).
  ceres::LossFunction* NewLoss();
  // The edges' DCS weights at the current poses into w_ and their losses; the largest change.
  double Reweight();

  double* AngleBlock(int k) { return &rotation_[static_cast<size_t>(k)]; }  // 2-D
  double* TranslationBlock(int k) { return &translation_[static_cast<size_t>(2 * k)]; }
  double* PoseBlock(int k) { return &pose7_[static_cast<size_t>(7 * k)]; }

  const PoseGraphOptions& options_;
  const int d_;
  const size_t n_;
  std::vector<double> rotation_, translation_;
  std::vector<double> pose7_;  // 3-D: q (x y z w) then t per pose
  ceres::Problem problem_;
  ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>> pose_manifold_;
  std::vector<ceres::ResidualBlockId> blocks_;
  // dcs: each edge's loss a constant weight (its DCS s^2), reset between
  // rounds of the refinement (iteratively reweighted least squares: the
  // DCS cost redescends, which a Ceres loss may not).
  std::vector<ceres::LossFunctionWrapper*> weights_;
  // The edges' DCS weights at the current poses.
  std::vector<double> w_;
  double phi_ = 0;  // set at the first reweighting
};

void Refinement::InitParameters(const Indexed& x) {
  const int d = d_;
  const size_t n = n_;
  rotation_.resize(n * (d == 2 ? 1 : 4));
  translation_.resize(n * d);
  for (size_t k = 0; k < n; ++k) {
    if (d == 2) {
      rotation_[k] = PlanarAngle(x.poses[k].RotationMatrix());
    } else {
      const Eigen::Quaterniond& q = x.poses[k].rotation;
      rotation_[4 * k] = q.x();
      rotation_[4 * k + 1] = q.y();
      rotation_[4 * k + 2] = q.z();
      rotation_[4 * k + 3] = q.w();
    }
    for (int a = 0; a < d; ++a) translation_[d * k + a] = x.poses[k].translation[a];
  }
  pose7_.resize(d == 3 ? 7 * n : 0);
  for (size_t k = 0; k < pose7_.size() / 7; ++k) {
    std::copy(&rotation_[4 * k], &rotation_[4 * k + 4], &pose7_[7 * k]);
    std::copy(&translation_[3 * k], &translation_[3 * k + 3], &pose7_[7 * k + 4]);
  }
}

ceres::LossFunction* Refinement::NewLoss() {
  if (options_.robust != "dcs") return nullptr;
  weights_.push_back(new ceres::LossFunctionWrapper(nullptr, ceres::TAKE_OWNERSHIP));
  return weights_.back();
}

void Refinement::AddResidualBlocks(const PoseGraph& g, const Indexed& x) {
  const bool full = options_.objective == "full";
  for (size_t e = 0; e < g.edges.size(); ++e) {
    const auto [i, j] = x.ends[e];
    ceres::CostFunction* cost = EdgeCost(g.edges[e], d_, full);
    if (d_ == 3) {
      blocks_.push_back(problem_.AddResidualBlock(cost, NewLoss(), PoseBlock(i), PoseBlock(j)));
    } else {
      blocks_.push_back(problem_.AddResidualBlock(cost, NewLoss(), AngleBlock(i), TranslationBlock(i), AngleBlock(j),
                                                  TranslationBlock(j)));
    }
  }
}

void Refinement::SetManifoldsAndAnchors(const std::vector<int>& anchors) {
  if (d_ == 3) {
    for (size_t k = 0; k < n_; ++k) problem_.SetManifold(PoseBlock(static_cast<int>(k)), &pose_manifold_);
  }
  for (int a : anchors) {
    if (d_ == 3) {
      problem_.SetParameterBlockConstant(PoseBlock(a));
    } else {
      problem_.SetParameterBlockConstant(AngleBlock(a));
      problem_.SetParameterBlockConstant(TranslationBlock(a));
    }
  }
}

double Refinement::Reweight() {
  std::vector<double> e2(blocks_.size());
  for (size_t e = 0; e < blocks_.size(); ++e) {
    double cost = 0;
    problem_.EvaluateResidualBlock(blocks_[e], false, &cost, nullptr, nullptr);
    e2[e] = 2 * cost;
  }
  if (phi_ == 0) phi_ = DcsPhi(options_, e2);
  double change = 0;
  for (size_t e = 0; e < blocks_.size(); ++e) {
    const double fresh = DcsWeight(phi_, e2[e]);
    change = std::max(change, std::abs(fresh - w_[e]));
    w_[e] = fresh;
    weights_[e]->Reset(new ceres::ScaledLoss(nullptr, fresh, ceres::TAKE_OWNERSHIP), ceres::TAKE_OWNERSHIP);
  }
  return change;
}

void Refinement::Solve(const PoseGraph& g, PoseGraphSummary* summary) {
  ceres::Solver::Options s;
  ConfigureSolver(options_, &s);
  s.max_num_iterations = options_.max_iterations;
  s.function_tolerance = options_.function_tolerance;
  s.gradient_tolerance = 1e-12;
  s.parameter_tolerance = 1e-12;
  ceres::Solver::Summary result;
  w_.assign(blocks_.size(), 1.0);
  const int rounds = options_.robust == "dcs" ? 20 : 1;
  for (int round = 0; round < rounds && !g.edges.empty() && options_.max_iterations > 0; ++round) {
    if (options_.robust == "dcs" && Reweight() < 1e-3 && round > 0) break;
    ceres::Solve(s, &problem_, &result);
    summary->iterations += static_cast<int>(result.iterations.size());
  }
  if (options_.robust == "dcs") {
    Reweight();
    summary->downweighted_edges =
        static_cast<int>(std::count_if(w_.begin(), w_.end(), [](double x) { return x < 0.25; }));
  }
  summary->termination = result.message;
}

void Refinement::Covariances(const std::vector<int>& anchors, const std::string& source, PoseGraphSummary* summary) {
  const int d = d_;
  const size_t n = n_;
  std::vector<std::pair<const double*, const double*>> wanted;
  std::vector<bool> free(n, true);
  for (int a : anchors) free[static_cast<size_t>(a)] = false;
  for (size_t k = 0; k < n; ++k) {
    if (!free[k]) continue;
    const int i = static_cast<int>(k);
    if (d == 3) {
      wanted.emplace_back(PoseBlock(i), PoseBlock(i));
    } else {
      wanted.emplace_back(AngleBlock(i), AngleBlock(i));
      wanted.emplace_back(AngleBlock(i), TranslationBlock(i));
      wanted.emplace_back(TranslationBlock(i), TranslationBlock(i));
    }
  }
  const std::vector<Eigen::MatrixXd> blocks =
      MarginalCovariances(problem_, [](const double*) { return false; }, wanted, source);
  summary->covariances.assign(n, Eigen::MatrixXd::Zero(d == 3 ? 6 : 3, d == 3 ? 6 : 3));
  auto next = blocks.begin();
  for (size_t k = 0; k < n; ++k) {
    if (!free[k]) continue;
    Eigen::MatrixXd& c = summary->covariances[k];
    if (d == 3) {
      // Ceres' quaternion tangent turns by twice its norm: the rotation vector is 2 delta.
      Eigen::Matrix<double, 6, 6> scale = Eigen::Matrix<double, 6, 6>::Identity();
      scale.topLeftCorner<3, 3>() *= 2.0;
      c = scale * *next++ * scale;
    } else {
      c(0, 0) = (*next++)(0, 0);
      c.block<1, 2>(0, 1) = *next;
      c.block<2, 1>(1, 0) = next++->transpose();
      c.block<2, 2>(1, 1) = *next++;
    }
  }
}

void Refinement::Poses(Indexed* x) const {
  const int d = d_;
  for (size_t k = 0; k < n_; ++k) {
    Eigen::Matrix3d r3 = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t3 = Eigen::Vector3d::Zero();
    if (d == 2) {
      r3 = Eigen::AngleAxisd(rotation_[k], Eigen::Vector3d::UnitZ()).toRotationMatrix();
    } else {
      const double* p = &pose7_[7 * k];
      r3 = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized().toRotationMatrix();
    }
    for (int a = 0; a < d; ++a) t3[a] = d == 3 ? pose7_[7 * k + 4 + a] : translation_[2 * k + a];
    x->poses[k] = Rigid3(r3, t3);
  }
}

}  // namespace

double SeSyncObjective(const PoseGraph& graph) { return Objective(graph, Completed(graph), false, nullptr); }
double FullObjective(const PoseGraph& graph) { return Objective(graph, Completed(graph), true, nullptr); }

PoseGraphSummary OptimizePoseGraph(const PoseGraphOptions& options, const std::string& source, PoseGraph* graph) {
  CheckOptionsOrThrow(options);
  PoseGraph& g = *graph;
  const bool full = options.objective == "full";
  Indexed x = IndexGraph(g);
  if (x.ids.empty()) throw InputError(source, 0, "the graph has no vertices");
  PoseGraphSummary summary;
  summary.poses = static_cast<int>(x.ids.size());
  summary.edges = static_cast<int>(g.edges.size());
  const std::vector<int> anchors = Anchors(g, x, source);
  Chain(g, anchors.front(), &x);
  const int unreached = static_cast<int>(std::count(x.has_pose.begin(), x.has_pose.end(), false));
  if (unreached > 0) {
    throw InputError(source, 0,
                     fmt::format("{} of {} vertices are not connected to vertex {} by edges", unreached, x.ids.size(),
                                 x.ids[anchors.front()]));
  }
  int repaired = 0;
  summary.given_objective = Objective(g, x, full, &repaired);
  if (full && repaired > 0) {
    spdlog::warn("{}: {} of {} information matrices are not positive definite; repaired (eigenvalues clamped)",
                 source, repaired, g.edges.size());
  }
  summary.repaired_information = full ? repaired : 0;

  Timer t_init;
  if (options.initialization == "chordal") {
    if (g.dimension == 2) {
      Chordal<2>(options, g, anchors, &x);
    } else {
      Chordal<3>(options, g, anchors, &x);
    }
  }
  summary.initialization_s = t_init.ElapsedSeconds();
  summary.initialized_objective = Objective(g, x, full, nullptr);

  Timer t_refine;
  Refinement refinement(options, g, x, anchors);
  refinement.Solve(g, &summary);
  summary.refinement_s = t_refine.ElapsedSeconds();
  if (options.covariances) {
    Timer t_cov;
    refinement.Covariances(anchors, source, &summary);
    summary.covariance_s = t_cov.ElapsedSeconds();
  }
  refinement.Poses(&x);
  summary.final_objective = Objective(g, x, full, nullptr);
  // The vertices in place: the file's first, then those it lacked.
  g.vertices.clear();
  for (size_t k = 0; k < x.ids.size(); ++k) g.vertices.push_back({x.ids[k], x.poses[k]});
  return summary;
}

}  // namespace seamap
