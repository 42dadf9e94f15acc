// Middlebury 2003 cones and teddy (real data, SEAMAP_DATA): seamap's dense
// matcher against OpenCV's stereo_match settings on the non-occluded pixels.
#include <iostream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/fs.h"
#include "seamap/dense/disparity.h"
#include "support/test_support.h"

namespace seamap {
namespace {

// Middlebury 2003 (non-occluded pixels): seamap's matcher against OpenCV's
// stereo_match settings on the same pair.
TEST(DisparityRealData, MiddleburyBeatsOpenCvsSampleSettings) {
  for (const char* scene : {"cones", "teddy"}) {
    const fs::path dir = testing::DataDir() / "middlebury_2003" / scene;
    ASSERT_TRUE(fs::exists(dir / "im2.ppm")) << dir;
    const cv::Mat l = cv::imread((dir / "im2.ppm").string(), cv::IMREAD_COLOR);
    const cv::Mat r = cv::imread((dir / "im6.ppm").string(), cv::IMREAD_COLOR);
    const cv::Mat truth = ReadDisparity((dir / "disp2.pgm").string(), 4.0);
    const cv::Mat truth_right = ReadDisparity((dir / "disp6.pgm").string(), 4.0);
    DisparityOptions reference;
    reference.preset = "opencv";
    const DisparityScores ours = ScoreDisparity(ComputeDisparity(l, r, DisparityOptions{}), truth, truth_right);
    const DisparityScores theirs = ScoreDisparity(ComputeDisparity(l, r, reference), truth, truth_right);
    std::cerr << scene << ": seamap bad2 " << ours.bad2 << " density " << ours.density << "; opencv bad2 " << theirs.bad2
              << " density " << theirs.density << "\n";
    EXPECT_LT(ours.bad2, theirs.bad2) << scene;
    // Fewer bad pixels, at a lower density for now (cones 89 %, teddy 85 %, against 91 and 89 %).
    EXPECT_GT(ours.density, 0.82) << scene;
  }
}

}  // namespace
}  // namespace seamap
