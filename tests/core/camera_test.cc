#include <gtest/gtest.h>

#include <random>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "seamap/camera/stereo_rig.h"
#include "seamap/core/error.h"
#include "support/test_support.h"

namespace seamap {
namespace {

// width, height, fx, fy, cx, cy, distortion (k1 k2 p1 p2 k3).
PinholeCamera TestCamera() { return {640, 480, 600, 602, 322, 238, {-0.08, 0.02, 0.001, -0.0005, 0.003}}; }

StereoRig TestRig() {
  StereoRig rig;
  rig.left = TestCamera();
  rig.right = TestCamera();
  rig.right.cx = 318;
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.01, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  rig.right_from_left = Rigid3(r, -(r * Eigen::Vector3d(0.1, 0.001, 0.0)));
  return rig;
}

TEST(Camera, ProjectMatchesOpenCv) {
  const PinholeCamera c = TestCamera();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.6, 0.6), z(0.5, 5.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 200; ++i) {
    const double depth = z(rng);
    points.emplace_back(u(rng) * depth, u(rng) * depth, depth);
  }
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMatrixCv(c), DistortionCv(c), expected);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d p = c.Project({points[i].x, points[i].y, points[i].z});
    EXPECT_NEAR(p.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(p.y(), expected[i].y, 1e-9);
  }
}

TEST(Camera, UndistortInvertsDistortToMicroPixels) {
  const PinholeCamera c = TestCamera();
  double worst = 0;
  for (int v = 0; v < c.height; v += 20) {
    for (int u = 0; u < c.width; u += 20) {
      const Eigen::Vector2d px(u, v);
      const Eigen::Vector2d back = c.Distort(c.Undistort(px));
      worst = std::max(worst, (back - px).norm());
      const Eigen::Vector3d ray = c.Ray(px);
      EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
      EXPECT_LT((c.Project(ray) - px).norm(), 1e-6);
    }
  }
  EXPECT_LT(worst, 1e-6);
}

TEST(StereoRig, YamlRoundTrip) {
  const fs::path dir = testing::FreshDir("StereoRig.YamlRoundTrip");
  const StereoRig rig = TestRig();
  WriteStereoRigYaml(rig, (dir / "stereo.yaml").string());
  const StereoRig back = ReadStereoRigYaml((dir / "stereo.yaml").string());
  EXPECT_EQ(back.left.width, 640);
  EXPECT_EQ(back.right.height, 480);
  EXPECT_DOUBLE_EQ(back.right.cx, 318);
  EXPECT_DOUBLE_EQ(back.left.distortion[4], 0.003);
  EXPECT_TRUE(back.right_from_left.translation.isApprox(rig.right_from_left.translation, 1e-12));
  EXPECT_LT(RotationAngleBetween(back.right_from_left.rotation, rig.right_from_left.rotation), 1e-12);
  EXPECT_NEAR(back.BaselineM(), std::hypot(0.1, 0.001), 1e-9);
}

TEST(StereoRig, RejectsMissingAndMalformedKeys) {
  const fs::path dir = testing::FreshDir("StereoRig.Rejects");
  const fs::path path = dir / "stereo.yaml";
  {
    cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480 << "K1" << cv::Mat::eye(3, 3, CV_64F);
  }
  try {
    ReadStereoRigYaml(path.string());
    FAIL() << "accepted a calibration without D1";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'D1'"), std::string::npos) << e.what();
  }
  // Values that parse but cannot be a rig's: each names its key and why.
  const cv::Mat k = (cv::Mat_<double>(3, 3) << 800, 0, 320, 0, 800, 240, 0, 0, 1);
  struct Case {
    double width, fx, fy, cx, rscale, tx;
    const char* fragment;
  };
  for (const Case& c : std::vector<Case>{
           {640, 800, 800, 320, 2.0, -0.1, "key 'R': expected a rotation matrix"},
           {640, 800, 800, 320, 1.0, -100, "key 'T': a baseline of 100 m, expected 0.005 to 10 m (T is in metres"},
           {640, 800, 800, 320, 1.0, 0, "key 'T': a baseline of 0 m"},
           {640.5, 800, 800, 320, 1.0, -0.1,
            "key 'image_width': expected a positive integer number of pixels, found 640.5"},
           {640, 1, 1, 320, 1.0, -0.1, "key 'K1': fx 1 px for an image 640 px wide"},
           {640, 800, 80, 320, 1.0, -0.1, "key 'K1': fx 800 and fy 80 px differ"},
           {640, 800, 800, 3200, 1.0, -0.1, "key 'K1': principal point (3200, 240) outside the 640x480 image"},
       }) {
    {
      cv::Mat k1 = k.clone();
      k1.at<double>(0, 0) = c.fx;
      k1.at<double>(1, 1) = c.fy;
      k1.at<double>(0, 2) = c.cx;
      cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
      fs << "image_width" << c.width << "image_height" << 480 << "K1" << k1 << "D1" << cv::Mat::zeros(1, 5, CV_64F)
         << "K2" << k << "D2" << cv::Mat::zeros(1, 5, CV_64F) << "R" << cv::Mat::eye(3, 3, CV_64F) * c.rscale << "T"
         << cv::Mat(cv::Vec3d(c.tx, 0, 0));
    }
    try {
      ReadStereoRigYaml(path.string());
      ADD_FAILURE() << "accepted: " << c.fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.fragment), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ReadStereoRigYaml((dir / "absent.yaml").string()), IoError);
}

TEST(StereoRig, RectificationPutsCorrespondencesOnOneRow) {
  const StereoRig rig = TestRig();
  const StereoRectification rect = ComputeRectification(rig, 0.0);
  EXPECT_NEAR(rect.baseline_m, rig.BaselineM(), 1e-9);
  EXPECT_FALSE(rect.rectified.HasDistortion());
  // A 3D point seen by both raw cameras lands on the same rectified row, and
  // its rectified disparity gives back its depth.
  cv::Mat R2;
  cv::Mat R1 = rect.R1;
  R2 = rect.R2;
  Eigen::Matrix3d r1, r2;
  cv::cv2eigen(R1, r1);
  cv::cv2eigen(R2, r2);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.2, -0.1, 2.0), Eigen::Vector3d(-0.4, 0.3, 3.0)}) {
    const Eigen::Vector3d pl = r1 * p;
    const Eigen::Vector3d pr = r2 * (rig.right_from_left * p);
    const PinholeCamera& c = rect.rectified;
    const Eigen::Vector2d ul = c.Project(pl),
                          ur(c.fx * pr.x() / pr.z() + rect.P2.at<double>(0, 2), c.fy * pr.y() / pr.z() + c.cy);
    EXPECT_NEAR(ul.y(), ur.y(), 1e-6);
    EXPECT_NEAR(c.fx * rect.baseline_m / (ul.x() - ur.x()), pl.z(), 1e-6);
  }
  // Remapping works on real image buffers.
  cv::Mat left(480, 640, CV_8UC1, cv::Scalar(100)), right = left.clone(), lr, rr;
  RectifyPair(ComputeRectificationMaps(rig, rect), left, right, &lr, &rr);
  EXPECT_EQ(lr.size(), left.size());
  EXPECT_EQ(lr.at<uint8_t>(240, 320), 100);
}

}  // namespace
}  // namespace seamap
