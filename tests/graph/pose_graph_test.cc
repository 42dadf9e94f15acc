// Pose graphs: g2o reading and writing, and `OptimizePoseGraph` on synthetic
// graphs with known answers (noise-free: the truth exactly; noisy: the same
// optimum whatever the start), then on real benchmark files (label realdata,
// in pose_graph_realdata_test.cc).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "seamap/core/error.h"
#include "seamap/formats/pose_graph.h"
#include "seamap/geometry/rotation.h"
#include "seamap/graph/pose_graph.h"
#include "support/test_support.h"

namespace seamap {
namespace {

Eigen::Quaterniond RandomRotation(std::mt19937* rng, double sigma_rad) {
  std::normal_distribution<double> g(0.0, sigma_rad);
  const Eigen::Vector3d w(g(*rng), g(*rng), g(*rng));
  if (w.norm() < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()));
}

// A 3-D grid-like path: `n` poses along a helix, odometry edges and a loop
// edge every `loop_every` poses to the pose one turn earlier; measurements
// with the given noise (0: exact). Information: 1 / sigma^2 (floors at 1e-4).
PoseGraph Helix(int n, int loop_every, double sigma_t, double sigma_r, uint32_t seed, std::vector<Rigid3>* truth) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  truth->clear();
  const int per_turn = 20;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / per_turn;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a + M_PI / 2, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.1 * std::sin(a), Eigen::Vector3d::UnitX()));
    truth->push_back(Rigid3(q, Eigen::Vector3d(5 * std::cos(a), 5 * std::sin(a), 0.3 * k / per_turn)));
  }
  PoseGraph graph;
  graph.dimension = 3;
  auto add = [&](int i, int j) {
    PoseGraphEdge e;
    e.from = i;
    e.to = j;
    const Rigid3 m = (*truth)[i].Inverse() * (*truth)[j];
    e.to_in_from = Rigid3(RandomRotation(&rng, sigma_r) * m.rotation,
                          m.translation + sigma_t * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    e.information.setZero();
    // The rotation block is over the quaternion's vector part (half the angle).
    e.information.topLeftCorner<3, 3>().diagonal().setConstant(1.0 / std::max(1e-4, sigma_t * sigma_t));
    e.information.bottomRightCorner<3, 3>().diagonal().setConstant(4.0 / std::max(1e-4, sigma_r * sigma_r));
    graph.edges.push_back(e);
  };
  for (int k = 1; k < n; ++k) add(k - 1, k);
  for (int k = per_turn; k < n; k += loop_every) add(k - per_turn, k);
  return graph;
}

double PositionError(const PoseGraph& g, const std::vector<Rigid3>& truth) {
  // Both in the frame of vertex 0 (the gauge).
  const Rigid3 t0 = truth[0].Inverse();
  Rigid3 e0;
  double worst = 0;
  for (const PoseGraphVertex& v : g.vertices) {
    if (v.id == 0) e0 = v.pose.Inverse();
  }
  for (const PoseGraphVertex& v : g.vertices) {
    worst = std::max(worst, ((e0 * v.pose).translation - (t0 * truth[v.id]).translation).norm());
  }
  return worst;
}

TEST(G2o, ThreeDimensionalRoundTrip) {
  std::vector<Rigid3> truth;
  PoseGraph g = Helix(30, 5, 0.01, 0.01, 3, &truth);
  for (int k = 0; k < 30; ++k) g.vertices.push_back({k, truth[k]});
  g.fixed = {0};
  g.edges[3].information(0, 4) = g.edges[3].information(4, 0) = 0.25;  // off-diagonal terms survive
  const fs::path path = testing::FreshDir("G2o.RoundTrip") / "graph.g2o";
  WriteG2o(g, path.string());
  const PoseGraph back = ReadG2o(path.string());
  EXPECT_EQ(back.dimension, 3);
  ASSERT_EQ(back.vertices.size(), g.vertices.size());
  ASSERT_EQ(back.edges.size(), g.edges.size());
  EXPECT_EQ(back.fixed, g.fixed);
  for (size_t k = 0; k < g.vertices.size(); ++k) {
    EXPECT_EQ(back.vertices[k].id, g.vertices[k].id);
    EXPECT_LT((back.vertices[k].pose.translation - g.vertices[k].pose.translation).norm(), 1e-12);
    EXPECT_LT(RotationAngleBetween(back.vertices[k].pose.rotation, g.vertices[k].pose.rotation), 1e-12);
  }
  for (size_t k = 0; k < g.edges.size(); ++k) {
    EXPECT_EQ(back.edges[k].from, g.edges[k].from);
    EXPECT_EQ(back.edges[k].to, g.edges[k].to);
    EXPECT_LT((back.edges[k].information - g.edges[k].information).norm(), 1e-9);
    EXPECT_LT((back.edges[k].to_in_from.translation - g.edges[k].to_in_from.translation).norm(), 1e-12);
  }
}

TEST(G2o, TwoDimensionalRecordsAndErrors) {
  const fs::path dir = testing::FreshDir("G2o.TwoD");
  const fs::path ok = testing::WriteText(dir, "ok.g2o",
                                         "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 1.5\n"
                                         "EDGE_SE2 0 1 1 0 1.5 10 0 0 10 0 40\n");
  const PoseGraph g = ReadG2o(ok.string());
  EXPECT_EQ(g.dimension, 2);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_DOUBLE_EQ(g.edges[0].information(2, 2), 40.0);
  EXPECT_NEAR(Eigen::AngleAxisd(g.vertices[1].pose.rotation).angle(), 1.5, 1e-12);
  // Bad lines name the file and line and say what was expected.
  const fs::path short_edge = testing::WriteText(dir, "short.g2o", "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 1.5 10 0\n");
  testing::ExpectErrorAt([&] { ReadG2o(short_edge.string()); }, testing::At(short_edge, 2), "expected 11 numbers");
  const fs::path mixed = testing::WriteText(dir, "mixed.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n");
  testing::ExpectErrorAt([&] { ReadG2o(mixed.string()); }, testing::At(mixed, 2), "3-D record in a 2-D graph");
  const fs::path unknown = testing::WriteText(dir, "unknown.g2o", "VERTEX_XY 0 1 2\n");
  testing::ExpectErrorAt([&] { ReadG2o(unknown.string()); }, testing::At(unknown, 1), "unsupported record 'VERTEX_XY'");
}

TEST(PoseGraphOptimizer, NoiseFreeGraphRecoversTheTruthFromNoVertices) {
  std::vector<Rigid3> truth;
  PoseGraph g = Helix(120, 3, 0.0, 0.0, 1, &truth);
  for (const char* objective : {"sesync", "full"}) {
    PoseGraph h = g;
    PoseGraphOptions o;
    o.objective = objective;
    const PoseGraphSummary s = OptimizePoseGraph(o, "helix", &h);
    EXPECT_EQ(s.poses, 120);
    EXPECT_LT(s.final_objective, 1e-12) << objective;
    EXPECT_LT(PositionError(h, truth), 1e-6) << objective;
  }
}

TEST(PoseGraphOptimizer, ChordalStartReachesTheOptimumThatTheTruthLeadsTo) {
  // Noisy measurements; from the truth, Levenberg-Marquardt reaches the
  // optimum nearby. From nothing (chordal initialisation) the same; from a
  // start with large rotation errors, chordal still gets there.
  std::vector<Rigid3> truth;
  const PoseGraph g = Helix(200, 2, 0.02, 0.01, 7, &truth);
  PoseGraph from_truth = g;
  for (int k = 0; k < 200; ++k) from_truth.vertices.push_back({k, truth[k]});
  PoseGraphOptions given;
  given.initialization = "given";
  given.function_tolerance = 1e-12;
  const double reference = OptimizePoseGraph(given, "helix", &from_truth).final_objective;
  PoseGraph from_chordal = g;
  std::mt19937 rng(2);
  for (int k = 0; k < 200; ++k) from_chordal.vertices.push_back({k, Rigid3(RandomRotation(&rng, 1.0), truth[k].translation)});
  PoseGraphOptions chordal;
  chordal.function_tolerance = 1e-12;
  const PoseGraphSummary s = OptimizePoseGraph(chordal, "helix", &from_chordal);
  EXPECT_GT(s.given_objective, 100 * reference);
  EXPECT_LT(s.initialized_objective, 1.5 * reference);
  EXPECT_NEAR(s.final_objective, reference, 1e-6 * reference);
  EXPECT_NEAR(SeSyncObjective(from_chordal), s.final_objective, 1e-9 * reference);
  EXPECT_LT(PositionError(from_chordal, truth), 0.2);
  // At the default stopping rule, within 0.1 % of that optimum.
  PoseGraph quick = g;
  EXPECT_NEAR(OptimizePoseGraph(PoseGraphOptions{}, "helix", &quick).final_objective, reference, 1e-3 * reference);
}

TEST(PoseGraphOptimizer, AWrongLoopClosureCannotBendTheGraphUnderDcs) {
  // A false loop closure, as confident as the true ones, joins two places
  // 8 m apart as if they were the same. Plainly it drags the graph by metres;
  // with dynamic covariance scaling the result matches the clean graph's.
  std::vector<Rigid3> truth;
  const PoseGraph clean = Helix(200, 2, 0.02, 0.01, 7, &truth);
  PoseGraph wrong = clean;
  PoseGraphEdge bad = wrong.edges.back();
  bad.from = 35;
  bad.to = 150;
  bad.to_in_from = Rigid3::Identity();
  wrong.edges.push_back(bad);
  PoseGraphOptions dcs;
  dcs.robust = "dcs";
  PoseGraph reference = clean;
  OptimizePoseGraph(PoseGraphOptions{}, "clean", &reference);
  const double clean_error = PositionError(reference, truth);
  PoseGraph plain = wrong;
  OptimizePoseGraph(PoseGraphOptions{}, "wrong", &plain);
  EXPECT_GT(PositionError(plain, truth), 1.0);
  PoseGraph robust = wrong;
  const PoseGraphSummary s = OptimizePoseGraph(dcs, "wrong", &robust);
  EXPECT_LT(PositionError(robust, truth), clean_error + 0.05);
  EXPECT_GE(s.downweighted_edges, 1);
  // On the clean graph DCS changes nothing.
  PoseGraph c = clean;
  const PoseGraphSummary sc = OptimizePoseGraph(dcs, "clean", &c);
  EXPECT_EQ(sc.downweighted_edges, 0);
  EXPECT_NEAR(PositionError(c, truth), clean_error, 1e-3);
  EXPECT_LT(s.downweighted_edges, 5);  // the true edges keep their weight
}

TEST(PoseGraphOptimizer, MarginalCovariancesOfAChainCompoundAsFirstOrderTheorySays) {
  // 2-D: vertex 0 fixed, then two 1 m steps straight ahead, each with
  // covariance S over (theta, x, y). Pose 1: S. Pose 2: J S J^T + S, J the
  // compounding Jacobian (a heading error at pose 1 moves pose 2 sideways).
  PoseGraph g;
  g.dimension = 2;
  const Eigen::Vector3d sigma(0.01, 0.1, 0.05);  // theta (rad), x, y (m)
  for (int k = 0; k < 2; ++k) {
    PoseGraphEdge e;
    e.from = k;
    e.to = k + 1;
    e.to_in_from = Rigid3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0));
    e.information.setZero();
    e.information(0, 0) = 1 / (sigma[1] * sigma[1]);  // g2o order: x, y, theta
    e.information(1, 1) = 1 / (sigma[2] * sigma[2]);
    e.information(2, 2) = 1 / (sigma[0] * sigma[0]);
    g.edges.push_back(e);
  }
  PoseGraphOptions o;
  o.objective = "full";
  o.covariances = true;
  const PoseGraphSummary s = OptimizePoseGraph(o, "chain", &g);
  ASSERT_EQ(s.covariances.size(), 3u);
  const Eigen::Matrix3d big_s = sigma.cwiseAbs2().asDiagonal();
  Eigen::Matrix3d j;
  j << 1, 0, 0, 0, 1, 0, 1, 0, 1;  // (theta, x, y) of pose 2 w.r.t. pose 1's
  EXPECT_LT(s.covariances[0].norm(), 1e-15);
  EXPECT_LT((s.covariances[1] - big_s).norm(), 1e-6 * big_s.norm());
  EXPECT_LT((s.covariances[2] - (j * big_s * j.transpose() + big_s)).norm(), 1e-6 * big_s.norm());
}

TEST(PoseGraphOptimizer, ThreeDimensionalCovarianceMatchesMonteCarlo) {
  // The helix with noise: the spread of the optimised last pose over many
  // noise draws against the covariance the optimiser reports.
  std::vector<Rigid3> truth;
  PoseGraphOptions o;
  o.objective = "full";
  o.function_tolerance = 1e-10;
  Eigen::Matrix<double, 6, 6> scatter = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> reported = Eigen::Matrix<double, 6, 6>::Zero();
  const int runs = 60;
  for (int run = 0; run < runs; ++run) {
    PoseGraph g = Helix(60, 4, 0.02, 0.01, 100 + run, &truth);
    o.covariances = run == 0;
    const PoseGraphSummary s = OptimizePoseGraph(o, "helix", &g);
    if (run == 0) reported = s.covariances[59];
    // Vertex 0 holds the gauge at the identity: the truth in its frame.
    const Rigid3& p = g.vertices[59].pose;
    const Rigid3 t = truth[0].Inverse() * truth[59];
    Eigen::Matrix<double, 6, 1> e;
    e << RotationVector(p.rotation * t.rotation.inverse()), p.translation - t.translation;
    scatter += e * e.transpose() / runs;
  }
  // Per axis, the scatter's variance within 40 % of the reported one (60 draws).
  for (int k = 0; k < 6; ++k) {
    EXPECT_GT(scatter(k, k), 0.6 * reported(k, k)) << k;
    EXPECT_LT(scatter(k, k), 1.4 * reported(k, k)) << k;
  }
}

TEST(PoseGraphOptimizer, DisconnectedGraphIsAClearError) {
  std::vector<Rigid3> truth;
  PoseGraph g = Helix(10, 100, 0.0, 0.0, 1, &truth);
  g.edges.erase(g.edges.begin() + 4);  // 0-4 and 5-9 apart
  testing::ExpectErrorAt([&] { OptimizePoseGraph(PoseGraphOptions{}, "split.g2o", &g); }, "split.g2o",
                         "5 of 10 vertices are not connected to vertex 0");
}

TEST(PoseGraphOptimizer, IndefiniteInformationIsRepairedUnderTheFullObjective) {
  std::vector<Rigid3> truth;
  PoseGraph g = Helix(40, 4, 0.0, 0.0, 1, &truth);
  g.edges[5].information(2, 2) = -1.0;  // not positive definite
  PoseGraphOptions o;
  o.objective = "full";
  const PoseGraphSummary s = OptimizePoseGraph(o, "bad", &g);
  EXPECT_EQ(s.repaired_information, 1);
  EXPECT_LT(PositionError(g, truth), 1e-6);
}

}  // namespace
}  // namespace seamap
