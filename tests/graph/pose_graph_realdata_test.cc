// `OptimizePoseGraph` on standard benchmark graphs (label realdata): from the
// files' own data, the SE-Sync objective within 0.1 % of SE-Sync's certified
// optimum f* (IJRR 2019, tables 1 and 2; given to 4 digits).
#include <gtest/gtest.h>

#include "seamap/formats/pose_graph.h"
#include "seamap/graph/pose_graph.h"
#include "support/test_support.h"

namespace seamap {
namespace {

double Optimised(const std::string& name) {
  const fs::path path = testing::DataDir() / "pose_graph" / "se_sync_g2o" / (name + ".g2o");
  if (!fs::exists(path)) {
    ADD_FAILURE() << "real data missing: " << path << " (set SEAMAP_DATA)";
    return 0;
  }
  PoseGraph g = ReadG2o(path.string());
  OptimizePoseGraph(PoseGraphOptions{}, path.string(), &g);
  return SeSyncObjective(g);
}

TEST(PoseGraphRealData, CsailWithoutVerticesReachesTheCertifiedOptimum) {
  EXPECT_NEAR(Optimised("CSAIL"), 31.70, 0.001 * 31.70);
}

TEST(PoseGraphRealData, IntelReachesTheCertifiedOptimum) { EXPECT_NEAR(Optimised("intel"), 52.35, 0.001 * 52.35); }

TEST(PoseGraphRealData, ParkingGarageReachesTheCertifiedOptimum) {
  EXPECT_NEAR(Optimised("parking-garage"), 1.263, 0.001 * 1.263);
}

}  // namespace
}  // namespace seamap
