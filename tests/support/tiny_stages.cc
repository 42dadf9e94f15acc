#include "support/tiny_stages.h"

#include <gtest/gtest.h>

#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/loops.h"
#include "seamap/optimize/optimize.h"
#include "support/test_support.h"

namespace seamap::testing {

fs::path TinyThrough(const std::string& name, const std::string& last) {
  const fs::path out = FreshDir(name) / "out";
  const Workspace workspace(out);
  IngestOptions ingest;
  ingest.mission = TinySurvey().string();
  RunIngest(ingest, workspace);
  if (last == "ingest") return out;
  RunOdometry(OdometryOptions{}, workspace);
  if (last == "odometry") return out;
  RunLoops(LoopOptions{}, workspace);
  if (last == "loops") return out;
  EXPECT_EQ(last, "optimize");
  RunOptimize(OptimizeOptions{}, workspace);
  return out;
}

}  // namespace seamap::testing
