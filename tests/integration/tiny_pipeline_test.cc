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
  // Every command-line error exits 2, as the README says (not CLI11's own codes).
  const fs::path empty = testing::FreshDir("TinyPipeline.CommandLine");
  for (const std::string& bad : {std::string("dem"), "dem --out " + empty.string() + " --no-such-flag",
                                 "run " + TinySurvey().string() + " --out " + empty.string() + " --cores abc",
                                 "dem --out " + empty.string() + " --tile-cells 10"}) {
    EXPECT_EQ(RunCommand(SeamapBinary() + " " + bad, &log), 2) << bad << ": " << log;
  }
  EXPECT_NE(log.find("'dem.tile_cells': expected 64..8192, found '10'"), std::string::npos) << log;
  // An unknown command or key is named with the closest known one.
  EXPECT_EQ(RunCommand(SeamapBinary() + " dme --out " + empty.string(), &log), 2);
  EXPECT_NE(log.find("unknown command 'dme' (did you mean 'dem'?)"), std::string::npos) << log;
  EXPECT_EQ(RunCommand(SeamapBinary() + " run " + TinySurvey().string() + " --out " + (empty / "x").string() +
                           " --set dem.tile_cell=128",
                       &log),
            2);
  EXPECT_NE(log.find("did you mean 'dem.tile_cells'?"), std::string::npos) << log;
  // --help gives each option's type, unit, range and default.
  EXPECT_EQ(RunCommand(SeamapBinary() + " dem --help", &log), 0);
  EXPECT_NE(log.find("--tile-cells INT=1024"), std::string::npos) << log;
  EXPECT_NE(log.find("(cells; 64..8192)"), std::string::npos) << log;
  // A stage run without its inputs names the missing file and the stage to run first.
  EXPECT_EQ(RunCommand(SeamapBinary() + " dem --out " + empty.string(), &log), 1) << log;
  EXPECT_NE(log.find((empty / "work" / "ingest" / "mission_info.yaml").string() + ": missing; run seamap ingest first"),
            std::string::npos)
      << log;
  EXPECT_TRUE(fs::is_empty(empty)) << "a refused stage writes nothing";
  // A dry run lists the jobs with the reason each would run, and creates nothing.
  const fs::path planned = empty / "planned";
  EXPECT_EQ(RunCommand(SeamapBinary() + " run " + TinySurvey().string() + " --out " + planned.string() + " --dry-run",
                       &log),
            0)
      << log;
  EXPECT_NE(log.find("would run dem_plan"), std::string::npos) << log;
  EXPECT_NE(log.find("because: Missing output files"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(planned));
}

}  // namespace
}  // namespace seamap
