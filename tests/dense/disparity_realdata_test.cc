// Middlebury 2003 cones and teddy (real data, SEAMAP_DATA): seamap's dense
// matcher against OpenCV's stereo_match settings on the non-occluded pixels.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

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
    DisparityConfidence confidence;
    const cv::Mat d = ComputeDisparity(l, r, DisparityOptions{}, &confidence);
    const DisparityScores ours = ScoreDisparity(d, truth, truth_right);
    const DisparityScores theirs = ScoreDisparity(ComputeDisparity(l, r, reference), truth, truth_right);
    std::cerr << scene << ": seamap bad2 " << ours.bad2 << " density " << ours.density << "; opencv bad2 " << theirs.bad2
              << " density " << theirs.density << "\n";
    // The target. Measured: cones 1.67 % at 94.8 % against 2.91 % at
    // 90.9 %; teddy 2.12 % at 91.0 % against 5.72 % at 89.0 %.
    EXPECT_LE(ours.bad2, 0.6 * theirs.bad2) << scene;
    EXPECT_GE(ours.density, theirs.density) << scene;

    // The confidence ranks the disparities: the quarter with the largest
    // sigma has several times the bad pixels of the quarter with the
    // smallest (measured bad-1: cones 5.6 % against 1.0 %, teddy 6.7 % against 3.5 %).
    std::vector<float> sigmas;
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x)
        if (!std::isnan(confidence.sigma_px.at<float>(y, x))) sigmas.push_back(confidence.sigma_px.at<float>(y, x));
    ASSERT_GT(sigmas.size(), 0.8 * d.total()) << scene;
    std::sort(sigmas.begin(), sigmas.end());
    const float low = sigmas[sigmas.size() / 4], high = sigmas[3 * sigmas.size() / 4];
    cv::Mat certain = d.clone(), doubtful = d.clone();
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const float s = confidence.sigma_px.at<float>(y, x);
        if (!(s <= low)) certain.at<float>(y, x) = NAN;
        if (!(s >= high)) doubtful.at<float>(y, x) = NAN;
      }
    }
    const double bad_certain = ScoreDisparity(certain, truth, truth_right).bad1;
    const double bad_doubtful = ScoreDisparity(doubtful, truth, truth_right).bad1;
    std::cerr << scene << ": bad1 of the most certain quarter " << bad_certain << ", of the most doubtful "
              << bad_doubtful << "\n";
    EXPECT_GT(bad_doubtful, 1.5 * bad_certain) << scene;
  }
}

}  // namespace
}  // namespace seamap
