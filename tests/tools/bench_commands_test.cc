// The benchmark subcommands through the binary, on real data (SEAMAP_DATA):
// their table flags reach the solvers (a result against the certified or
// measured truth), and a value out of range exits 2 naming the key and range.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "seamap/core/fs.h"
#include "support/test_support.h"

namespace seamap {
namespace {

using testing::DataDir;
using testing::FreshDir;
using testing::RunCommand;
using testing::SeamapBinary;

// Runs `seamap ARGS` (-q), expecting exit `code`; returns what it printed.
std::string Seamap(const std::string& args, int code) {
  std::string out;
  EXPECT_EQ(RunCommand(SeamapBinary() + " -q " + args, &out), code) << args << "\n" << out;
  return out;
}

// The JSON object a command printed last (its lines from the last "{" line).
nlohmann::json LastJson(const std::string& printed) {
  const size_t start = printed.rfind("\n{");
  return nlohmann::json::parse(printed.substr(start == std::string::npos ? 0 : start + 1));
}

TEST(BenchCommands, OptimizeGraphReachesTheCertifiedOptimumAndChecksItsFlags) {
  const fs::path g2o = DataDir() / "pose_graph" / "se_sync_g2o" / "intel.g2o";
  ASSERT_TRUE(fs::exists(g2o)) << "real data missing: " << g2o << " (set SEAMAP_DATA)";
  const fs::path dir = FreshDir("BenchCommands.OptimizeGraph");
  const nlohmann::json j =
      LastJson(Seamap("optimize-graph " + g2o.string() + " --output " + (dir / "out.g2o").string() +
                          " --max-iterations 200 --threads 2",
                      0));
  EXPECT_NEAR(j["sesync_objective"].get<double>(), 52.35, 0.001 * 52.35);  // SE-Sync's certified f*
  EXPECT_TRUE(fs::exists(dir / "out.g2o"));
  const std::string bad = Seamap("optimize-graph " + g2o.string() + " --output " + (dir / "x.g2o").string() +
                                     " --max-iterations -1",
                                 2);
  EXPECT_NE(bad.find("optimize_graph.max_iterations': expected >= 0, found '-1'"), std::string::npos) << bad;
  EXPECT_FALSE(fs::exists(dir / "x.g2o"));
}

TEST(BenchCommands, BundleAdjustBalLowersTheCostAndChecksItsFlags) {
  const fs::path bal = DataDir() / "bal" / "dubrovnik-3-7-pre.txt";
  ASSERT_TRUE(fs::exists(bal)) << "real data missing: " << bal << " (set SEAMAP_DATA)";
  const nlohmann::json j = LastJson(Seamap("bundle-adjust-bal " + bal.string() + " --solver dense_schur", 0));
  EXPECT_EQ(j["solver"], "dense_schur");
  EXPECT_LT(j["final_cost"].get<double>(), j["initial_cost"].get<double>() / 20);
  const std::string bad = Seamap("bundle-adjust-bal " + bal.string() + " --loss-scale 0", 2);
  EXPECT_NE(bad.find("bundle_adjust_bal.loss_scale': expected > 0, found '0'"), std::string::npos) << bad;
}

TEST(BenchCommands, DisparityScoresMiddleburyWithTheGivenScaleAndChecksItsFlags) {
  const fs::path teddy = DataDir() / "middlebury_2003" / "teddy";
  ASSERT_TRUE(fs::exists(teddy / "im2.ppm")) << "real data missing: " << teddy << " (set SEAMAP_DATA)";
  const fs::path dir = FreshDir("BenchCommands.Disparity");
  const std::string pair = (teddy / "im2.ppm").string() + " " + (teddy / "im6.ppm").string() + " --output " +
                           (dir / "d.tif").string() + " --gt " + (teddy / "disp2.pgm").string() + " --gt-right " +
                           (teddy / "disp6.pgm").string();
  // Middlebury 2003 stores 4 x the disparity: scored at that scale the
  // matcher is mostly right; read at scale 1 the truth is 4 x too far.
  const nlohmann::json right = LastJson(Seamap("disparity " + pair + " --gt-scale 4", 0));
  const nlohmann::json wrong = LastJson(Seamap("disparity " + pair + " --gt-scale 1", 0));
  EXPECT_LT(right["bad2"].get<double>(), 0.2) << right.dump();
  EXPECT_GT(wrong["bad2"].get<double>(), 0.8) << wrong.dump();
  const std::string bad = Seamap("disparity " + pair + " --repeat 0", 2);
  EXPECT_NE(bad.find("disparity.repeat': expected >= 1, found '0'"), std::string::npos) << bad;
}

}  // namespace
}  // namespace seamap
