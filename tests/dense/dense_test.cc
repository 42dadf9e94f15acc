// seamap dense on the tiny simulated survey: chunked runs equal to one run,
// bad input, the options' constraints (the products against the truth:
// tests/integration/products_test.cc).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"
#include "seamap/dense/dense.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/image_list.h"
#include "seamap/ingest/ingest.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

TEST(Dense, ChunkedRunsWriteTheSameCloudsAsOneRun) {
  const fs::path out = testing::TinyThrough("Dense.Chunks", "optimize");
  DenseOptions o;
  o.chunk_pairs = 20;
  RunDense(o, Workspace(out));
  const DenseFiles files = Workspace(out).Dense();
  const std::string c0 = ReadTextFile(files.Cloud(0)), c1 = ReadTextFile(files.Cloud(1));
  fs::remove(files.Cloud(0));
  fs::remove(files.CloudInfo(1));
  RunDense(o, Workspace(out), 1);
  testing::ExpectErrorAt([&] { MergeDense(o, Workspace(out)); }, files.CloudInfo(0).string(), "chunk 0 of 2 missing");
  RunDense(o, Workspace(out), 0);
  const DenseSummary s = MergeDense(o, Workspace(out));
  EXPECT_EQ(s.chunks, 2);
  EXPECT_EQ(ReadTextFile(files.Cloud(0)), c0);
  EXPECT_EQ(ReadTextFile(files.Cloud(1)), c1);
  const DenseCloud cloud = ReadDenseCloud(files.Cloud(1).string(), files.CloudInfo(1).string());
  ASSERT_GT(cloud.size(), 1000u);
  EXPECT_EQ(cloud.pair.front(), 20);
  EXPECT_EQ(cloud.pair.back(), 34);
  EXPECT_THROW(RunDense(o, Workspace(out), 2), OptionError);
}

// `seamap run` plans the chunks before ingest, which may skip pairs: the
// pairs left are spread over the planned chunks, none empty.
TEST(Dense, ThePairsLeftAreSpreadOverThePlannedChunks) {
  DenseOptions o;
  o.chunk_pairs = 20;
  EXPECT_EQ(DenseChunkCount(35, o), 2);
  EXPECT_EQ(DenseChunkPairs(35, o, 1), std::make_pair(20, 35));
  o.planned_chunks = 2;  // as planned: unchanged
  EXPECT_EQ(DenseChunkPairs(35, o, 0), std::make_pair(0, 20));
  // 41 pairs planned (3 chunks), 38 left after ingest.
  o.planned_chunks = 3;
  EXPECT_EQ(DenseChunkCount(38, o), 3);
  EXPECT_EQ(DenseChunkPairs(38, o, 0), std::make_pair(0, 12));
  EXPECT_EQ(DenseChunkPairs(38, o, 1), std::make_pair(12, 25));
  EXPECT_EQ(DenseChunkPairs(38, o, 2), std::make_pair(25, 38));
}

// A chunk whose pairs give no point at all (black frames that reached dense
// with ingest's checks bypassed) says so in words, not as an I/O failure.
TEST(Dense, AChunkWithoutAPointSaysWhy) {
  const fs::path out = testing::TinyThrough("Dense.NoPoint", "optimize");
  const Workspace w(out);
  std::vector<ImagePair> pairs = ReadImageList(w.Ingest().Images().string());
  const cv::Mat like = cv::imread(pairs[0].left, cv::IMREAD_UNCHANGED);
  const fs::path black = out.parent_path() / "black.png";
  ASSERT_TRUE(cv::imwrite(black.string(), cv::Mat(like.size(), like.type(), cv::Scalar::all(0))));
  for (size_t i = 20; i < pairs.size(); ++i) pairs[i].left = pairs[i].right = black.string();
  WriteImageList(pairs, w.Ingest().Images().string());
  DenseOptions o;
  o.chunk_pairs = 20;
  testing::ExpectErrorAt([&] { RunDense(o, w, 1); }, "dense chunk 1",
                         "stereo matching found no 3D point in pairs 20..34");
  EXPECT_FALSE(fs::exists(w.Dense().Cloud(1)));
}

TEST(Dense, NeedsTheOptimisedPosesAndReadableImages) {
  const fs::path out = testing::FreshDir("Dense.Missing") / "out";
  IngestOptions ingest;
  ingest.mission = testing::TinySurvey().string();
  RunIngest(ingest, Workspace(out));
  testing::ExpectErrorAt([&] { RunDense(DenseOptions{}, Workspace(out)); }, "poses.csv", "run seamap optimize first");
}

TEST(DenseOptions, DefaultsPassAndEachConstraintFails) {
  testing::ExpectDefaultsPassAndEachBreakFails<DenseOptions>(
      {{[](DenseOptions* o) { o->min_range_m = 0; }, "min_range_m"},
       {[](DenseOptions* o) { o->max_range_m = 0.1; }, "max_range_m"},
       {[](DenseOptions* o) { o->disparity_sigma_floor_px = 0; }, "disparity_sigma_floor_px"},
       {[](DenseOptions* o) { o->disparity_sigma_px = 0; }, "disparity_sigma_px"},
       {[](DenseOptions* o) { o->border_px = -1; }, "border_px"},
       {[](DenseOptions* o) { o->voxel_gsd = -1; }, "voxel_gsd"},
       {[](DenseOptions* o) { o->outlier_neighbours = 1; }, "outlier_neighbours"},
       {[](DenseOptions* o) { o->outlier_sigma = 0; }, "outlier_sigma"},
       {[](DenseOptions* o) { o->chunk_pairs = 0; }, "chunk_pairs"},
       {[](DenseOptions* o) { o->threads = -1; }, "threads"},
       {[](DenseOptions* o) { o->disparity.subpixel_window = 4; }, "subpixel_window"},
       {[](DenseOptions* o) { o->disparity.lr_check = "both"; }, "lr_check"},
       {[](DenseOptions* o) { o->disparity.lr_max_diff_px = 0; }, "lr_max_diff_px"},
       {[](DenseOptions* o) { o->disparity.mode = "hh4"; }, "mode"}});
}

}  // namespace
}  // namespace seamap
