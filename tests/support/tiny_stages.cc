#include "support/tiny_stages.h"

#include <gtest/gtest.h>

#include "seamap/ingest/ingest.h"
#include "seamap/loops/loops.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/optimize.h"
#include "support/test_support.h"

namespace seamap::testing {

fs::path TinyThrough(const std::string& name, const std::string& last) {
  const fs::path out = FreshDir(name) / "out";
  const Workspace workspace(out);
  Ingest(TinySurvey(), out);
  if (last == "ingest") return out;
  RunOdometry(OdometryOptions{}, workspace);
  if (last == "odometry") return out;
  RunLoops(LoopOptions{}, workspace);
  if (last == "loops") return out;
  EXPECT_EQ(last, "optimize");
  RunOptimize(OptimizeOptions{}, workspace);
  return out;
}

IngestSummary Ingest(const fs::path& mission, const fs::path& out, bool use_fixes, const std::string& navigation,
                     bool check_images, bool strict) {
  IngestOptions o;
  if (strict) o.on_bad_image = o.on_bad_record = "fail";
  o.mission = mission.string();
  o.use_fixes = use_fixes;
  o.navigation = navigation;
  o.check_images = check_images;
  return RunIngest(o, Workspace(out));
}

}  // namespace seamap::testing
