// The ACFR and KITTI layouts: their malformed inputs are rejected with the
// file, the line and what was expected; IngestOptions::Check.
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/formats/acfr.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/ingest/ingest.h"
#include "support/test_support.h"

namespace seamap {
namespace {

using testing::ExpectErrorAt;

IngestSummary Ingest(const fs::path& folder, bool check_images = true) {
  IngestOptions o;
  o.mission = folder.string();
  o.check_images = check_images;
  return RunIngest(o, Workspace(folder.parent_path() / "out"));
}

fs::path MakeKitti(const std::string& name, int frames = 3) {
  const fs::path dir = testing::FreshDir(name) / "seq";
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  for (int i = 0; i < frames; ++i) {
    const std::string f = "00000" + std::to_string(i) + ".png";
    // A textured picture, and the right camera's view of it 4 px to the left.
    cv::Mat left(32, 64, CV_8UC1);
    cv::RNG rng(i);
    rng.fill(left, cv::RNG::UNIFORM, 0, 256);
    cv::GaussianBlur(left, left, cv::Size(0, 0), 1.5);  // blobs a tracker can follow
    cv::normalize(left, left, 0, 255, cv::NORM_MINMAX);
    cv::Mat right = cv::Mat::zeros(left.size(), left.type());
    left.colRange(4, 64).copyTo(right.colRange(0, 60));
    cv::imwrite((dir / "image_0" / f).string(), left);
    cv::imwrite((dir / "image_1" / f).string(), right);
  }
  std::ofstream(dir / "calib.txt") << "P0: 50 0 32 0 0 50 16 0 0 0 1 0\nP1: 50 0 32 -25 0 50 16 0 0 0 1 0\n"
                                      "P2: 50 0 32 0 0 50 16 0 0 0 1 0\n";
  return dir;
}

TEST(KittiLayout, ReadsAndRejectsMalformedParts) {
  {
    const fs::path d = MakeKitti("Kitti.Ok");
    const IngestSummary s = Ingest(d);
    EXPECT_EQ(s.num_pairs, 3);
    EXPECT_EQ(s.source, MissionSource::kKitti);
  }
  {
    const fs::path d = MakeKitti("Kitti.NoCalib");
    fs::remove(d / "calib.txt");
    ExpectErrorAt([&] { Ingest(d); }, d.string(), "expected calib.txt");
  }
  {
    const fs::path d = MakeKitti("Kitti.BadP");
    std::ofstream(d / "calib.txt") << "P0: 50 0 32 0 0 50 16 0 0 0 1 0\nP1: 50 0 32 -25 0 50 16 0 0 0 1\n";
    ExpectErrorAt([&] { Ingest(d); }, (d / "calib.txt").string() + ":2:", "expected a 3x4 projection matrix");
  }
  {
    const fs::path d = MakeKitti("Kitti.NoRight");
    fs::remove(d / "image_1" / "000001.png");
    ExpectErrorAt([&] { Ingest(d); }, (d / "image_1" / "000001.png").string(), "missing right image");
  }
  {
    const fs::path d = MakeKitti("Kitti.ShortTimes");
    std::ofstream(d / "times.txt") << "0.0\n0.1\n";
    ExpectErrorAt([&] { Ingest(d); }, (d / "times.txt").string(), "2 times for 3 images");
  }
  {
    const fs::path d = MakeKitti("Kitti.BackwardTimes");
    std::ofstream(d / "times.txt") << "0.0\n0.2\n0.1\n";
    ExpectErrorAt([&] { Ingest(d); }, (d / "times.txt").string() + ":3:", "strictly increasing");
  }
  {
    const fs::path d = MakeKitti("Kitti.WrongSize");
    cv::imwrite((d / "image_1" / "000002.png").string(), cv::Mat(30, 64, CV_8UC1, cv::Scalar(1)));
    ExpectErrorAt([&] { Ingest(d); }, (d / "image_1" / "000002.png").string(), "image is 64x30");
  }
}

fs::path MakeAcfr(const std::string& name, const std::string& pose_lines) {
  const fs::path dir = testing::FreshDir(name) / "acfr";
  fs::create_directories(dir);
  std::ofstream(dir / "stereo_pose_est.data") << "\n% STEREO_POSE_FILE VERSION 2\n%\nORIGIN_LATITUDE  37.54\n"
                                                 "ORIGIN_LONGITUDE 137.9383\n"
                                              << pose_lines;
  std::ofstream(dir / "rig.calib") << "2\n\n64 32 50 0 32 0 50 16 0 0 1 0 0 0 0 1 0 0 0 1 0 0 0 1 0 0 0\n"
                                      "64 32 50 0 32 0 50 16 0 0 1 0 0 0 0 1 0 0 0 1 0 0 0 1 -0.07 0 0\n";
  return dir;
}

const std::string kPose1 =
    "8 \t100.5 \t37.5 \t137.9 \t-1.0 \t2.0 \t900.0 \t-0.1 \t0.0 \t-3.1 \tl1.png \tr1.png \t5.0 \t2.0 \t0\n";
const std::string kPose2 =
    "9 \t101.5 \t37.5 \t137.9 \t-1.5 \t2.5 \t900.1 \t-0.1 \t0.0 \t-3.1 \tl2.png \tr2.png \t5.0 \t2.0 \t1\n";

TEST(AcfrLayout, ReadsAndRejectsMalformedParts) {
  {
    const fs::path d = MakeAcfr("Acfr.Ok", kPose1 + kPose2);
    const IngestSummary s = Ingest(d, /*check_images=*/false);
    EXPECT_EQ(s.num_pairs, 2);
    const auto priors = ReadPosePriors((d.parent_path() / "out/work/ingest/pose_priors.csv").string());
    EXPECT_NEAR(std::sqrt(priors[0].covariance(0, 0)), 1.0, 1e-12);  // acfr_sigma_h_m default
  }
  {
    const fs::path d = MakeAcfr("Acfr.Images", kPose1 + kPose2);
    ExpectErrorAt([&] { Ingest(d); }, (d / "l1.png").string(),
                  "image missing (listed at " + (d / "stereo_pose_est.data").string() + ":6)");
  }
  {
    const fs::path d = MakeAcfr(
        "Acfr.BadNumber",
        kPose1 + "9 \t101.5 \t37.5 \t137.9 \tx \t2.5 \t900.1 \t-0.1 \t0.0 \t-3.1 \tl2.png \tr2.png \t5.0 \t2.0 \t1\n");
    ExpectErrorAt([&] { Ingest(d, false); }, (d / "stereo_pose_est.data").string() + ":7:",
                  "field X (north): expected a finite number, found 'x'");
  }
  {
    const fs::path d = MakeAcfr("Acfr.Backwards", kPose2 + kPose1);
    ExpectErrorAt([&] { Ingest(d, false); },
                  (d / "stereo_pose_est.data").string() + ":7:", "is not after the previous pose");
  }
  {
    const fs::path d = MakeAcfr(
        "Acfr.Flag",
        "8 \t100.5 \t37.5 \t137.9 \t-1.0 \t2.0 \t900.0 \t-0.1 \t0.0 \t-3.1 \tl1.png \tr1.png \t5.0 \t2.0 \t7\n");
    ExpectErrorAt([&] { Ingest(d, false); },
                  (d / "stereo_pose_est.data").string() + ":6:", "cross-over flag: expected 0 or 1");
  }
  {
    const fs::path d = testing::FreshDir("Acfr.NoOrigin") / "acfr";
    fs::create_directories(d);
    std::ofstream(d / "stereo_pose_est.data") << "% header\n" << kPose1;
    ExpectErrorAt([&] { ReadAcfrStereoPoses((d / "stereo_pose_est.data").string()); },
                  (d / "stereo_pose_est.data").string() + ":2:", "pose line before ORIGIN_LATITUDE");
  }
  {
    const fs::path d = MakeAcfr("Acfr.ShortCalib", kPose1);
    std::ofstream(d / "rig.calib") << "2\n64 32 50 0 32 0 50 16 0 0 1\n";
    ExpectErrorAt([&] { Ingest(d, false); }, (d / "rig.calib").string(), "expected 2 cameras of 27 values");
  }
  {
    const fs::path d = MakeAcfr("Acfr.NoCalib", kPose1);
    fs::remove(d / "rig.calib");
    ExpectErrorAt([&] { Ingest(d, false); }, d.string(),
                  "expected calib/stereo.yaml, stereo.yaml or exactly one .calib");
  }
  {
    const fs::path d = MakeAcfr("Acfr.Polar", kPose1);
    std::ofstream(d / "stereo_pose_est.data") << "ORIGIN_LATITUDE 85.0\nORIGIN_LONGITUDE 10.0\n" << kPose1;
    ExpectErrorAt([&] { Ingest(d, false); }, (d / "stereo_pose_est.data").string(), "outside UTM's range");
  }
  // Nothing was written by any of the failures.
  EXPECT_FALSE(fs::exists(testing::FreshDir("Acfr.Probe").parent_path() / "Acfr.BadNumber" / "out"));
}

TEST(IngestOptions, CheckEveryConstraint) {
  IngestOptions o;
  std::string why;
  EXPECT_FALSE(o.Check(&why));  // no mission
  o.mission = "m";
  EXPECT_TRUE(o.Check(&why)) << why;
  o.navigation = "gps";
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("navigation"), std::string::npos);
  o.navigation = "sensors";
  o.fix_gate_chi2 = 0;
  EXPECT_FALSE(o.Check(&why));
  o.fix_gate_chi2 = 9;
  o.max_gap_s = -1;
  EXPECT_FALSE(o.Check(&why));
  o.max_gap_s = 2;
  o.initial_sigma_h_m = 0;
  EXPECT_FALSE(o.Check(&why));
  o.initial_sigma_h_m = 1;
  o.acfr_sigma_h_m = 0;
  EXPECT_FALSE(o.Check(&why));
  o.acfr_sigma_h_m = 1;
  o.acfr_sigma_angle_rad = -0.1;
  EXPECT_FALSE(o.Check(&why));
}

}  // namespace
}  // namespace seamap
