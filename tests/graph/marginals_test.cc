// The marginal covariances (points Schur-complemented out, CHOLMOD's LDL'
// factor inverted on its pattern) against the dense inverse of the whole
// information matrix J'J, on small bundle-adjustment-shaped problems: poses
// on the quaternion manifold, odometry between them, points seen by two or
// three poses (some through a robust loss), the block diagonal and the cross
// blocks asked for, to 1e-9 relative.
#include <gtest/gtest.h>

#include <random>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "seamap/core/error.h"
#include "seamap/graph/marginals.h"

namespace seamap {
namespace {

using PoseManifold = ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;

// A point seen from a pose (x, y, z, w quaternion then translation): the
// point in the pose's frame, against a measurement, over sigma.
struct PointInPose {
  Eigen::Vector3d measured;
  double sigma;
  template <typename T>
  bool operator()(const T* pose, const T* point, T* r) const {
    const Eigen::Quaternion<T> q(pose[3], pose[0], pose[1], pose[2]);
    const Eigen::Matrix<T, 3, 1> t(pose[4], pose[5], pose[6]), x(point[0], point[1], point[2]);
    const Eigen::Matrix<T, 3, 1> local = q.conjugate() * (x - t);
    for (int k = 0; k < 3; ++k) r[k] = (local[k] - measured[k]) / sigma;
    return true;
  }
};

// The relative pose from i to j against a measurement (rotation error as
// twice the error quaternion's vector part).
struct Between {
  Eigen::Quaterniond q_measured;
  Eigen::Vector3d t_measured;
  double sigma;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    const Eigen::Quaternion<T> qa(a[3], a[0], a[1], a[2]), qb(b[3], b[0], b[1], b[2]);
    const Eigen::Matrix<T, 3, 1> ta(a[4], a[5], a[6]), tb(b[4], b[5], b[6]);
    const Eigen::Quaternion<T> e = q_measured.cast<T>().conjugate() * (qa.conjugate() * qb);
    const Eigen::Matrix<T, 3, 1> dt = qa.conjugate() * (tb - ta) - t_measured.cast<T>();
    for (int k = 0; k < 3; ++k) r[k] = T(2) * e.vec()[k] / sigma, r[k + 3] = dt[k] / sigma;
    return true;
  }
};

// A prior on a pose's position (and, with `full`, its rotation).
struct Prior {
  Eigen::Vector3d t;
  template <typename T>
  bool operator()(const T* pose, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (pose[4 + k] - t[k]) / 0.1;
    r[3] = pose[0] / 0.01, r[4] = pose[1] / 0.01, r[5] = pose[2] / 0.01;
    return true;
  }
};

struct Problem {
  std::vector<double> poses, points;  // 7 and 3 per block
  ceres::Problem problem;
  PoseManifold manifold;
  Problem() : problem(Options()) {}
  static ceres::Problem::Options Options() {
    ceres::Problem::Options o;
    o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return o;
  }
  double* Pose(int k) { return &poses[7 * k]; }
  double* Point(int m) { return &points[3 * m]; }
  bool IsPoint(const double* b) const { return b >= points.data() && b < points.data() + points.size(); }
};

// `n` poses along a line, each with a few points seen by it and the next
// one or two; odometry between consecutive poses, a prior on the first
// (none with `constant_first`: that pose is held constant instead).
void Build(int n, unsigned seed, bool constant_first, Problem* p) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  p->poses.resize(7 * n);
  const int per_pose = 4;
  p->points.resize(3 * per_pose * n);
  for (int k = 0; k < n; ++k) {
    Eigen::Quaterniond q = Eigen::AngleAxisd(0.1 * noise(rng), Eigen::Vector3d::Random().normalized()) *
                           Eigen::Quaterniond::Identity();
    double* x = p->Pose(k);
    x[0] = q.x(), x[1] = q.y(), x[2] = q.z(), x[3] = q.w();
    x[4] = k + 0.05 * noise(rng), x[5] = 0.05 * noise(rng), x[6] = 0.05 * noise(rng);
    p->problem.AddParameterBlock(x, 7, &p->manifold);
  }
  for (int m = 0; m < per_pose * n; ++m) {
    double* x = p->Point(m);
    x[0] = m / per_pose + noise(rng) * 0.5, x[1] = noise(rng), x[2] = 3 + 0.3 * noise(rng);
  }
  for (int k = 0; k + 1 < n; ++k) {
    auto* cost = new ceres::AutoDiffCostFunction<Between, 6, 7, 7>(
        new Between{Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * noise(rng), Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d(1 + 0.01 * noise(rng), 0.01 * noise(rng), 0), 0.05});
    p->problem.AddResidualBlock(cost, nullptr, p->Pose(k), p->Pose(k + 1));
  }
  if (constant_first) {
    p->problem.SetParameterBlockConstant(p->Pose(0));
  } else {
    p->problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Prior, 6, 7>(new Prior{Eigen::Vector3d::Zero()}),
                                nullptr, p->Pose(0));
  }
  for (int m = 0; m < per_pose * n; ++m) {
    const int first = m / per_pose;
    const int views = 2 + m % 2;
    for (int v = 0; v < views && first + v < n; ++v) {
      auto* cost = new ceres::AutoDiffCostFunction<PointInPose, 3, 7, 3>(
          new PointInPose{Eigen::Vector3d(noise(rng), noise(rng), 3 + noise(rng)), 0.02});
      // Some observations through a robust loss, at a residual where it bends.
      ceres::LossFunction* loss = (m + v) % 3 == 0 ? new ceres::HuberLoss(1.0) : nullptr;
      p->problem.AddResidualBlock(cost, loss, p->Pose(first + v), p->Point(m));
    }
  }
}

// The dense inverse of J'J over every non-constant block, and each block's
// first column in it.
Eigen::MatrixXd DenseCovariance(Problem* p, std::map<const double*, int>* offset) {
  ceres::Problem::EvaluateOptions o;
  std::vector<double*> blocks;
  p->problem.GetParameterBlocks(&blocks);
  int columns = 0;
  for (double* b : blocks) {
    if (p->problem.IsParameterBlockConstant(b)) continue;
    o.parameter_blocks.push_back(b);
    (*offset)[b] = columns;
    columns += p->problem.ParameterBlockTangentSize(b);
  }
  ceres::CRSMatrix crs;
  double cost = 0;
  EXPECT_TRUE(p->problem.Evaluate(o, &cost, nullptr, nullptr, &crs));
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int e = crs.rows[r]; e < crs.rows[r + 1]; ++e) j(r, crs.cols[e]) = crs.values[e];
  }
  EXPECT_EQ(crs.num_cols, columns);
  const Eigen::MatrixXd h = j.transpose() * j;
  return h.inverse();
}

void ExpectMatchesDense(int n, unsigned seed, bool constant_first) {
  Problem p;
  Build(n, seed, constant_first, &p);
  std::vector<std::pair<const double*, const double*>> wanted;
  for (int k = 0; k < n; ++k) wanted.emplace_back(p.Pose(k), p.Pose(k));
  // Cross blocks: neighbours, far apart (not in the information's pattern), both orders.
  wanted.emplace_back(p.Pose(1), p.Pose(2));
  wanted.emplace_back(p.Pose(n - 1), p.Pose(1));
  wanted.emplace_back(p.Pose(2), p.Pose(n - 2));
  const std::vector<Eigen::MatrixXd> got =
      MarginalCovariances(p.problem, [&](const double* b) { return p.IsPoint(b); }, wanted, "test");
  std::map<const double*, int> offset;
  const Eigen::MatrixXd dense = DenseCovariance(&p, &offset);
  ASSERT_EQ(got.size(), wanted.size());
  for (size_t w = 0; w < wanted.size(); ++w) {
    const auto [a, b] = wanted[w];
    ASSERT_EQ(got[w].rows(), 6);
    ASSERT_EQ(got[w].cols(), 6);
    if (!offset.count(a) || !offset.count(b)) {
      EXPECT_EQ(got[w].norm(), 0.0) << "a constant pose's blocks are zero";
      continue;
    }
    const Eigen::MatrixXd expected = dense.block(offset[a], offset[b], 6, 6);
    EXPECT_LT((got[w] - expected).norm(), 1e-9 * expected.norm())
        << "block " << w << "\ngot\n" << got[w] << "\nexpected\n" << expected;
  }
}

TEST(MarginalCovariances, MatchTheDenseInverseOnTheDiagonalAndTheCrossBlocksAskedFor) {
  for (unsigned seed : {1u, 2u, 3u}) ExpectMatchesDense(12, seed, false);
  ExpectMatchesDense(30, 4, false);
}

TEST(MarginalCovariances, AConstantBlockIsTheGaugeAndItsBlocksAreZero) { ExpectMatchesDense(10, 5, true); }

TEST(MarginalCovariances, SingularInformationAndTwoEliminatedBlocksInOneResidualAreErrors) {
  {
    // Neither a prior nor a constant pose: the whole problem can move.
    Problem p;
    Build(6, 6, false, &p);
    std::vector<ceres::ResidualBlockId> residuals;
    p.problem.GetResidualBlocks(&residuals);
    for (ceres::ResidualBlockId id : residuals) {
      std::vector<double*> blocks;
      p.problem.GetParameterBlocksForResidualBlock(id, &blocks);
      if (blocks.size() == 1) p.problem.RemoveResidualBlock(id);
    }
    try {
      MarginalCovariances(p.problem, [&](const double* b) { return p.IsPoint(b); }, {{p.Pose(1), p.Pose(1)}},
                          "mission.g2o");
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("mission.g2o"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos) << e.what();
    }
  }
  {
    // Eliminating the poses too: residuals join a pose and a point, both eliminated.
    Problem p;
    Build(6, 7, false, &p);
    EXPECT_THROW(MarginalCovariances(p.problem, [](const double*) { return true; }, {{p.Pose(1), p.Pose(1)}}, "x"),
                 Error);
  }
}

}  // namespace
}  // namespace seamap
