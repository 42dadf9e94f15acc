// `seamap loops` and `seamap optimize` on the tiny simulated survey: the loop
// closures against the true overlaps and relative poses, the loop-closed
// trajectory against the truth and the navigation, the products, and bad
// input.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/formats/loops.h"
#include "seamap/formats/pose_graph.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/loops.h"
#include "seamap/optimize/optimize.h"
#include "support/test_support.h"

namespace seamap {
namespace {

// The tiny survey through ingest and odometry, once per test binary.
const fs::path& Odometered() {
  static const fs::path out = [] {
    const fs::path o = testing::FreshDir("Loops.Tiny") / "out";
    IngestOptions ingest;
    ingest.mission = testing::TinySurvey().string();
    RunIngest(ingest, Workspace(o));
    RunOdometry(OdometryOptions{}, Workspace(o));
    return o;
  }();
  return out;
}

nlohmann::json Evaluate(const fs::path& out, const std::string& trajectory) {
  EvaluateOptions e;
  e.gt = (testing::TinySurvey() / "gt").string();
  e.products = (out / "products").string();
  e.trajectory = trajectory;
  return RunEvaluate(e);
}

TEST(Loops, TinySurveyLoopsAreTrueAndTheTrajectoryIsLoopClosed) {
  const fs::path out = Odometered();
  const LoopSummary s = RunLoops(LoopOptions{}, Workspace(out));
  EXPECT_GT(s.hypotheses, 0);
  RunOptimize(MissionGraphOptions{}, Workspace(out));
  const nlohmann::json j = Evaluate(out, "");
  ASSERT_EQ(j["trajectory_file"], "trajectory.csv");
  const nlohmann::json& loops = j["loops"];
  // The tiny survey's cross line and second strip revisit the first: 77
  // non-consecutive pairs overlap by 30 % or more.
  EXPECT_GT(loops["true_overlapping_pairs"].get<int>(), 50);
  EXPECT_EQ(loops["true_overlapping_tested"], loops["true_overlapping_pairs"]) << loops.dump(1);
  EXPECT_GE(loops["recall"].get<double>(), 0.9) << loops.dump(1);
  EXPECT_EQ(loops["false_accepted"].get<int>(), 0) << loops.dump(1);
  EXPECT_LT(loops["translation_rms_m"].get<double>(), 0.03) << loops.dump(1);
  // Loop-closed: the shape within 5 mm, 10x better than the navigation's.
  const double closed = j["trajectory"]["ate_aligned"]["rms_m"].get<double>();
  const double nav = Evaluate(out, "trajectory_navigation.csv")["trajectory"]["ate_aligned"]["rms_m"].get<double>();
  EXPECT_LT(closed, 0.005);
  EXPECT_LT(closed, 0.1 * nav) << "navigation " << nav;
  // The poses' covariances are of the right size (one survey: a loose band).
  const double nees = j["pose_consistency"]["mean_nees_per_dof"].get<double>();
  EXPECT_GT(nees, 0.25);
  EXPECT_LT(nees, 2.0);

  // The products: the graph opens as g2o with every pose, the trajectory has
  // every pair with its sigmas.
  const ProductFiles products = Workspace(out).Products();
  const PoseGraph g = ReadG2o(products.Graph().string());
  EXPECT_EQ(g.vertices.size(), 35u);
  EXPECT_GE(g.edges.size(), 34u + static_cast<size_t>(s.accepted));
  const auto rows = ReadTrajectoryCsv(products.TrajectoryCsv().string());
  ASSERT_EQ(rows.size(), 35u);
  for (const TrajectoryRow& r : rows) {
    EXPECT_TRUE(r.has_geodetic);
    EXPECT_GT(r.sigma[0], 0);
    EXPECT_LT(r.sigma[0], 2.0);
  }
  EXPECT_TRUE(fs::exists(products.TrajectoryGeojson()));
}

TEST(Loops, DeterministicForASeedWhateverTheThreads) {
  const fs::path out = Odometered();
  LoopOptions one;
  one.threads = 1;
  RunLoops(one, Workspace(out));
  const std::string first = ReadTextFile(Workspace(out).Products().Loops());
  RunLoops(LoopOptions{}, Workspace(out));
  EXPECT_EQ(ReadTextFile(Workspace(out).Products().Loops()), first);
}

TEST(Loops, BadLoopTableIsNamedWithItsLine) {
  const fs::path out = testing::FreshDir("Loops.Bad") / "out";
  fs::create_directories(out);
  fs::copy(Odometered() / "work", out / "work", fs::copy_options::recursive);
  fs::copy(Odometered() / "products", out / "products", fs::copy_options::recursive);
  const fs::path table = Workspace(out).Products().Loops();
  fs::remove(table);
  fs::remove(Workspace(out).Products().TrajectoryCsv());
  // No loop table: the file is named.
  testing::ExpectErrorAt([&] { RunOptimize(MissionGraphOptions{}, Workspace(out)); }, table.string(), "");
  // A row whose pairs are reversed: the line is named.
  RunLoops(LoopOptions{}, Workspace(out));
  std::vector<std::string> lines;
  {
    std::istringstream in(ReadTextFile(table));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_GT(lines.size(), 4u);
  const size_t comma = lines[3].find(',', lines[3].find(',') + 1);
  lines[3] = "9,2" + lines[3].substr(comma);
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  testing::WriteText(table.parent_path(), table.filename().string(), text);
  testing::ExpectErrorAt([&] { RunOptimize(MissionGraphOptions{}, Workspace(out)); }, testing::At(table, 4),
                         "expected 0 <= from < to");
  EXPECT_FALSE(fs::exists(Workspace(out).Products().TrajectoryCsv())) << "nothing half-written";
}

}  // namespace
}  // namespace seamap
