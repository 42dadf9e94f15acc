// End to end through the `seamap` command line: simulate(tiny) -> ingest ->
// evaluate, with the prior error checked against the simulator's drift and
// the stated uncertainty; bad input exits nonzero with a located message.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace seamap {
namespace {

using testing::RunCommand;
using testing::SeamapBinary;
using testing::TinySurvey;

nlohmann::json IngestAndEvaluate(const fs::path& out, const std::string& flags) {
  std::string log;
  EXPECT_EQ(RunCommand(SeamapBinary() + " ingest " + TinySurvey().string() + " --out " + out.string() + " " + flags, &log), 0) << log;
  std::string json;
  EXPECT_EQ(RunCommand(SeamapBinary() + " -q evaluate --gt " + (TinySurvey() / "gt").string() + " --products " +
                    (out / "products").string() + " --output " + (out / "eval.json").string(),
                &json),
            0)
      << json;
  return nlohmann::json::parse(ReadTextFile(out / "eval.json"))["trajectory"];
}

TEST(TinyPipeline, DeadReckonedPriorsDriftAsSimulated) {
  const fs::path out = testing::FreshDir("TinyPipeline.DR") / "out";
  const auto m = IngestAndEvaluate(out, "--no-fixes");
  const YAML::Node sim = YAML::LoadFile((TinySurvey() / "gt" / "simulation.yaml").string());
  const double drift = sim["dr_max_drift_m"].as<double>();
  ASSERT_EQ(m["pairs"].get<int>(), sim["pairs"].as<int>());
  // The DR starts from a fix with 0.5 m (1-sigma per axis) error; after best
  // alignment the residual is the drift's shape, bounded by the simulated drift.
  EXPECT_LT(m["ate_aligned"]["max_m"].get<double>(), drift + 0.05);
  EXPECT_LT(m["ate"]["rms_m"].get<double>(), 0.5 * 3 + drift);
  EXPECT_LT(m["ate"]["vertical_rms_m"].get<double>(), 0.05);  // pressure depth is accurate
  // Relative error per 10 m: the simulated 1-2 % drift, within a factor.
  EXPECT_LT(m["rpe"]["translation_pct"].get<double>(), 3.0);
  // The stated sigmas cover the errors: not overconfident.
  EXPECT_GE(m["horizontal_consistency"]["fraction_within_2sigma"].get<double>(), 0.9);
  EXPECT_LT(m["horizontal_consistency"]["mean_nees_per_dof"].get<double>(), 2.0);
}

TEST(TinyPipeline, FixedPriorsAreConsistentWithTheirSigma) {
  const fs::path out = testing::FreshDir("TinyPipeline.Fixes") / "out";
  const auto m = IngestAndEvaluate(out, "");
  EXPECT_GE(m["horizontal_consistency"]["fraction_within_2sigma"].get<double>(), 0.9);
  EXPECT_LT(m["horizontal_consistency"]["mean_nees_per_dof"].get<double>(), 2.0);
  EXPECT_LT(m["ate"]["rms_m"].get<double>(), 2.0);
}

TEST(TinyPipeline, CommandLineErrorsAndHelp) {
  std::string log;
  EXPECT_EQ(RunCommand(SeamapBinary() + " ingest /nonexistent/mission --out /tmp/seamap-never", &log), 1);
  EXPECT_NE(log.find("/nonexistent/mission"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists("/tmp/seamap-never"));
  EXPECT_EQ(RunCommand(SeamapBinary() + " simulate --out /tmp/x --preset huge", &log), 2) << log;
  EXPECT_NE(log.find("huge"), std::string::npos);
  EXPECT_EQ(RunCommand(SeamapBinary() + " ingest --fix-gate-chi2 -3 " + TinySurvey().string() + " --out /tmp/seamap-never", &log), 2);
  for (const char* stage : {"simulate", "ingest", "evaluate"}) {
    EXPECT_EQ(RunCommand(SeamapBinary() + " " + stage + " --help", &log), 0) << stage;
    EXPECT_NE(log.find("--out"), std::string::npos) << stage << ": " << log;
  }
}

}  // namespace
}  // namespace seamap
