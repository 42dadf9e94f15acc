// Dense disparity: a synthetic sloped plane with exact disparities, the
// scores on constructed maps, bad input.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/dense/disparity.h"

namespace seamap {
namespace {

// A textured left image and the right image of a plane whose disparity is
// d(x) = 20 + 0.05 x at left pixel x (the right pixel xr sees xl = (xr + 20) / 0.95).
void SlopedPair(cv::Mat* left, cv::Mat* right, cv::Mat* truth) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 255);
  cv::Mat noise(240, 400, CV_32F);
  for (int y = 0; y < noise.rows; ++y)
    for (int x = 0; x < noise.cols; ++x) noise.at<float>(y, x) = u(rng);
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), 1.2);
  cv::normalize(smooth, smooth, 0, 255, cv::NORM_MINMAX);
  smooth.convertTo(*left, CV_8U);
  cv::Mat map_x(smooth.size(), CV_32F), map_y(smooth.size(), CV_32F);
  *truth = cv::Mat(smooth.size(), CV_32F);
  for (int y = 0; y < smooth.rows; ++y) {
    for (int x = 0; x < smooth.cols; ++x) {
      map_x.at<float>(y, x) = (x + 20.0f) / 0.95f;
      map_y.at<float>(y, x) = static_cast<float>(y);
      truth->at<float>(y, x) = 20.0f + 0.05f * x;
    }
  }
  cv::Mat r;
  cv::remap(smooth, r, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REFLECT);
  r.convertTo(*right, CV_8U);
}

TEST(Disparity, SlopedPlaneToATenthOfAPixel) {
  cv::Mat left, right, truth;
  SlopedPair(&left, &right, &truth);
  const cv::Mat d = ComputeDisparity(left, right, DisparityOptions{});
  ASSERT_EQ(d.type(), CV_32F);
  // Away from the left border (no match there) and the image edges.
  const cv::Rect inner(80, 10, 300, 220);
  const DisparityScores s = ScoreDisparity(d(inner).clone(), truth(inner).clone());
  EXPECT_GT(s.density, 0.95);
  EXPECT_LT(s.bad1, 0.01);
  EXPECT_LT(s.mean_abs_error_px, 0.15);
  // Left of the smallest disparity nothing can match: invalid, not guessed.
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < 15; ++x) EXPECT_TRUE(std::isnan(d.at<float>(y, x))) << x << "," << y;
  }
}

TEST(Disparity, SubpixelRefinementLowersTheError) {
  cv::Mat left, right, truth;
  SlopedPair(&left, &right, &truth);
  const cv::Rect inner(80, 10, 300, 220);
  DisparityOptions sgbm_only;
  sgbm_only.subpixel_iterations = 0;
  DisparityConfidence confidence;
  const cv::Mat refined = ComputeDisparity(left, right, DisparityOptions{}, &confidence);
  const cv::Mat& sigma = confidence.sigma_px;
  const cv::Mat plain = ComputeDisparity(left, right, sgbm_only);
  const DisparityScores r = ScoreDisparity(refined(inner).clone(), truth(inner).clone());
  const DisparityScores p = ScoreDisparity(plain(inner).clone(), truth(inner).clone());
  EXPECT_GT(r.density, 0.95);
  // Measured: 0.094 -> 0.065 px (one iteration, window 11).
  EXPECT_LT(r.mean_abs_error_px, 0.8 * p.mean_abs_error_px) << p.mean_abs_error_px;
  // The refinement's sigma is of the order of its error.
  std::vector<float> s;
  for (int y = inner.y; y < inner.y + inner.height; ++y)
    for (int x = inner.x; x < inner.x + inner.width; ++x)
      if (!std::isnan(sigma.at<float>(y, x))) s.push_back(sigma.at<float>(y, x));
  ASSERT_GT(s.size(), 1000u);
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  EXPECT_GT(s[s.size() / 2], 0.001);
  EXPECT_LT(s[s.size() / 2], 0.1);
}

TEST(Disparity, ScoresCountOcclusionDensityAndBadPixels) {
  cv::Mat truth(1, 6, CV_32F, cv::Scalar(2.0f)), estimate(1, 6, CV_32F);
  truth.at<float>(0, 0) = 0;  // unknown
  estimate.at<float>(0, 1) = NAN;
  estimate.at<float>(0, 2) = 2.5f;
  estimate.at<float>(0, 3) = 3.5f;  // bad at 1 px
  estimate.at<float>(0, 4) = 4.5f;  // bad at 1 and 2 px
  estimate.at<float>(0, 5) = 2.0f;
  DisparityScores s = ScoreDisparity(estimate, truth);
  EXPECT_EQ(s.known, 5);
  EXPECT_EQ(s.estimated, 4);
  EXPECT_DOUBLE_EQ(s.density, 0.8);
  EXPECT_DOUBLE_EQ(s.bad1, 0.5);
  EXPECT_DOUBLE_EQ(s.bad2, 0.25);
  // The right view's truth disagrees at x - d = 3 (seen from x = 5): occluded.
  cv::Mat right(1, 6, CV_32F, cv::Scalar(2.0f));
  right.at<float>(0, 3) = 5.0f;
  s = ScoreDisparity(estimate, truth, right);
  EXPECT_EQ(s.known, 3);  // x = 0 unknown, x = 1 maps off the image, x = 5 occluded
  EXPECT_THROW(ScoreDisparity(estimate, cv::Mat(2, 6, CV_32F)), Error);
}

TEST(Disparity, PairsOfDifferentSizesAreRefused) {
  const cv::Mat a(100, 120, CV_8U, cv::Scalar(0)), b(100, 110, CV_8U, cv::Scalar(0));
  EXPECT_THROW(ComputeDisparity(a, b, DisparityOptions{}), Error);
  DisparityOptions o;
  o.num_disparities = 40;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("num_disparities"), std::string::npos) << why;
}

}  // namespace
}  // namespace seamap
