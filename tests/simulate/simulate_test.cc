// The survey simulator: exact ray casting, ground truth that reprojects
// consistently into both cameras, the promised drift, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include "render.h"
#include "seamap/camera/stereo_rig.h"
#include "seamap/core/csv.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rotation.h"
#include "seamap/ingest/ingest.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"
#include "seamap/simulate/simulate.h"
#include "support/test_support.h"
#include "terrain.h"

namespace seamap {
namespace {

using testing::TinySurvey;

TEST(Simulate, RayCastHitsTheFirstSurfacePointToATenthOfAMillimetre) {
  sim::TerrainSpec spec;
  spec.north_min_m = -3;
  spec.north_max_m = 3;
  spec.east_min_m = -3;
  spec.east_max_m = 3;
  spec.seed = 11;
  const sim::Terrain terrain(spec);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d origin(u(rng), u(rng), terrain.MinDepth() - 2.0);
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), 1.0).normalized();
    Eigen::Vector3d hit;
    if (!sim::IntersectTerrain(terrain, origin, dir, &hit)) continue;
    ++hits;
    EXPECT_NEAR(terrain.Depth(hit.x(), hit.y()), hit.z(), 1e-4);
    // Everything before the hit along the ray is water (above the seafloor).
    const double s_hit = (hit - origin).norm();
    for (double s = 0.0; s < s_hit - 1e-3; s += 0.002) {
      const Eigen::Vector3d p = origin + s * dir;
      ASSERT_LT(p.z(), terrain.Depth(p.x(), p.y()) + 1e-9) << "ray " << i << " passed through the seafloor";
    }
  }
  EXPECT_GT(hits, 1900);
  EXPECT_GT(terrain.MaxDepth() - terrain.MinDepth(), 0.3);
}

// Normalised cross-correlation of two equally sized patches.
double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat r;
  cv::matchTemplate(a, b, r, cv::TM_CCOEFF_NORMED);
  return r.at<float>(0, 0);
}

TEST(Simulate, GroundTruthDemPointsReprojectConsistentlyInBothCameras) {
  const MissionDescription mission = ReadMissionYaml(TinySurvey() / "mission.yaml");
  const StereoRig rig = ReadStereoRigYaml(mission.calibration.string());
  const auto truth = ReadTrajectoryCsv((TinySurvey() / "gt" / "trajectory.csv").string());
  const GeoRaster dem = ReadGeoTiff((TinySurvey() / "gt" / "dem.tif").string());
  const auto index = ReadImageIndex(mission.index);
  ASSERT_EQ(dem.epsg, 32755);
  const UtmZone zone{55, false};
  const LocalNedFrame frame(mission.origin);
  std::vector<double> matched, shifted;
  for (size_t i = 0; i < truth.size(); i += 5) {
    cv::Mat left, right;
    cv::cvtColor(cv::imread((mission.index.parent_path() / index[i].left).string()), left, cv::COLOR_BGR2GRAY);
    cv::cvtColor(cv::imread((mission.index.parent_path() / index[i].right).string()), right, cv::COLOR_BGR2GRAY);
    const Rigid3 left_from_world = truth[i].world_from_camera.Inverse();
    const Rigid3 right_from_world = rig.right_from_left * left_from_world;
    const Eigen::Vector3d c = truth[i].world_from_camera.translation;
    for (double dn = -0.5; dn <= 0.5; dn += 0.1) {
      for (double de = -0.5; de <= 0.5; de += 0.1) {
        // The true seafloor under this point, from the ground-truth DEM.
        const GeodeticPoint g = frame.ToGeodetic({c.x() + dn, c.y() + de, 0.0});
        const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, zone);
        const double elevation = dem.Sample(0, en.x(), en.y());
        ASSERT_FALSE(std::isnan(elevation));
        const Eigen::Vector3d point(c.x() + dn, c.y() + de, -elevation);
        const Eigen::Vector2d pl = rig.left.Project(left_from_world * point);
        const Eigen::Vector2d pr = rig.right.Project(right_from_world * point);
        const int h = 5;
        if (!rig.left.InImage(pl, h + 2) || !rig.right.InImage(pr, h + 8)) continue;
        cv::Mat a, b, b_off;
        cv::getRectSubPix(left, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pl.x(), pl.y()), a, CV_32F);
        cv::getRectSubPix(right, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pr.x(), pr.y()), b, CV_32F);
        cv::getRectSubPix(right, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pr.x() + 4, pr.y()), b_off, CV_32F);
        matched.push_back(Ncc(a, b));
        shifted.push_back(Ncc(a, b_off));
      }
    }
  }
  ASSERT_GT(matched.size(), 200u);
  std::sort(matched.begin(), matched.end());
  std::sort(shifted.begin(), shifted.end());
  const double median = matched[matched.size() / 2], median_shifted = shifted[shifted.size() / 2];
  EXPECT_GT(median, 0.9) << "true correspondences do not look alike";
  EXPECT_LT(median_shifted, median - 0.2) << "a 4 px error is not distinguishable: the test has no power";
}

TEST(Simulate, RingCamerasSeeTheSeafloorWhereIngestSaysTheyAre) {
  // The tiny survey with a five-camera ring, ingested: each ring camera's pose
  // (the true vehicle pose and the ring mount from work/ingest/ring.yaml)
  // must put ground-truth DEM points on matching patches in consecutive images.
  const fs::path dir = testing::FreshDir("Simulate.Ring");
  const fs::path mission_dir = testing::TinyRingSurvey();
  IngestOptions io;
  io.mission = mission_dir.string();
  const Workspace workspace(dir / "out");
  RunIngest(io, workspace);
  const auto ring = ReadCameraRingYaml(workspace.Ingest().Ring().string());
  const auto frames = ReadRingImageList(workspace.Ingest().RingImages().string());
  const auto truth = ReadTrajectoryCsv((mission_dir / "gt" / "trajectory.csv").string());
  const GeoRaster dem = ReadGeoTiff((mission_dir / "gt" / "dem.tif").string());
  ASSERT_EQ(ring.size(), 5u);
  ASSERT_EQ(frames.size(), truth.size());
  const MissionDescription mission = ReadMissionYaml(mission_dir / "mission.yaml");
  const LocalNedFrame frame(mission.origin);
  const UtmZone zone{55, false};
  auto elevation_at = [&](double n, double e) {
    const GeodeticPoint g = frame.ToGeodetic({n, e, 0.0});
    const Eigen::Vector2d en = GeodeticToUtm(g.latitude_deg, g.longitude_deg, zone);
    return dem.Sample(0, en.x(), en.y());
  };
  auto grey = [](const std::string& path) {
    cv::Mat g;
    cv::cvtColor(cv::imread(path), g, cv::COLOR_BGR2GRAY);
    return g;
  };
  std::vector<double> matched, shifted;
  for (size_t i = 0; i + 1 < truth.size(); i += 4) {
    auto world_from_vehicle = [&](size_t k) {
      return Rigid3(RotationFromRollPitchHeading(truth[k].rpy_rad), truth[k].position_ned_m);
    };
    for (size_t c = 0; c < ring.size(); ++c) {
      const Rigid3 a = world_from_vehicle(i) * ring[c].rig_from_camera;
      const Rigid3 b = world_from_vehicle(i + 1) * ring[c].rig_from_camera;
      const cv::Mat image_a = grey(frames[i].images[c]), image_b = grey(frames[i + 1].images[c]);
      // Around where the optical axis meets the seafloor.
      const Eigen::Vector3d axis = a.RotationMatrix().col(2), centre = a.translation;
      const double floor_depth = -elevation_at(centre.x(), centre.y());
      const Eigen::Vector3d foot = centre + axis * (floor_depth - centre.z()) / axis.z();
      for (double dn = -0.6; dn <= 0.6; dn += 0.15) {
        for (double de = -0.6; de <= 0.6; de += 0.15) {
          const double elevation = elevation_at(foot.x() + dn, foot.y() + de);
          if (std::isnan(elevation)) continue;
          const Eigen::Vector3d point(foot.x() + dn, foot.y() + de, -elevation);
          const Eigen::Vector3d xa = a.Inverse() * point, xb = b.Inverse() * point;
          if (xa.z() <= 0 || xb.z() <= 0) continue;
          const Eigen::Vector2d pa = ring[c].camera.Project(xa), pb = ring[c].camera.Project(xb);
          const int h = 5;
          if (!ring[c].camera.InImage(pa, h + 2) || !ring[c].camera.InImage(pb, h + 8)) continue;
          cv::Mat p, q, q_off;
          cv::getRectSubPix(image_a, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pa.x(), pa.y()), p, CV_32F);
          cv::getRectSubPix(image_b, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pb.x(), pb.y()), q, CV_32F);
          cv::getRectSubPix(image_b, cv::Size(2 * h + 1, 2 * h + 1), cv::Point2f(pb.x() + 4, pb.y()), q_off, CV_32F);
          matched.push_back(Ncc(p, q));
          shifted.push_back(Ncc(p, q_off));
        }
      }
    }
  }
  ASSERT_GT(matched.size(), 200u);
  std::sort(matched.begin(), matched.end());
  std::sort(shifted.begin(), shifted.end());
  const double median = matched[matched.size() / 2], median_shifted = shifted[shifted.size() / 2];
  std::printf("ring: %zu patches, median NCC %.3f at the true projections, %.3f 4 px off\n", matched.size(), median,
              median_shifted);
  EXPECT_GT(median, 0.8) << "true correspondences do not look alike (measured 0.87)";
  EXPECT_LT(median_shifted, median - 0.2) << "a 4 px error is not distinguishable: the test has no power";
}

TEST(Simulate, ARingRowMissingIsNamedAndNothingIsWritten) {
  const fs::path dir = testing::FreshDir("Simulate.RingErrors");
  SimulateOptions so;
  so.preset = "tiny";
  so.ring_cameras = 3;
  so.render_images = false;
  so.out = (dir / "mission").string();
  RunSimulate(so);
  const fs::path index = dir / "mission" / "images" / "ring.csv";
  std::vector<std::string> lines = testing::ReadLines(index);
  IngestOptions io;
  io.mission = so.out;
  io.check_images = false;
  lines.erase(lines.begin() + 3);  // the third pair's row
  testing::WriteLines(index, lines);
  testing::ExpectErrorAt([&] { RunIngest(io, Workspace(dir / "out")); }, index.string(), "no ring images within 1 ms");
  EXPECT_FALSE(fs::exists(dir / "out" / "work" / "ingest" / "ring.yaml"));
}

TEST(Simulate, NavigationDriftsOneToTwoPercentAndFixesAreSparse) {
  const YAML::Node info = YAML::LoadFile((TinySurvey() / "gt" / "simulation.yaml").string());
  EXPECT_GE(info["pairs"].as<int>(), 25);
  EXPECT_LE(info["pairs"].as<int>(), 40);
  const double relief = info["seafloor_relief_m"].as<double>();
  EXPECT_GE(relief, 0.5);
  EXPECT_LE(relief, 2.0);
  const auto fixes = ReadFixesCsv(TinySurvey() / "nav" / "usbl.csv");
  ASSERT_GE(fixes.size(), 1u);
  for (size_t k = 1; k < fixes.size(); ++k) {
    EXPECT_GE(fixes[k].time_s - fixes[k - 1].time_s, 10.0 - 1e-6);
    EXPECT_LE(fixes[k].time_s - fixes[k - 1].time_s, 20.0 + 0.1 + 1e-6);
  }
  // Drift over a longer survey, several seeds (navigation only: fast).
  for (uint64_t seed : {1, 2, 3}) {
    SimulateOptions o;
    o.out = (testing::FreshDir("Simulate.Drift") / "m").string();
    o.preset = "small";
    o.seed = seed;
    o.render_images = false;
    const SimulateSummary s = RunSimulate(o);
    EXPECT_GE(s.num_pairs, 150);
    EXPECT_LE(s.num_pairs, 250);
    EXPECT_GE(s.drift_fraction, 0.008) << "seed " << seed;
    EXPECT_LE(s.drift_fraction, 0.022) << "seed " << seed;
  }
}

TEST(Simulate, StripsSetTheSurveySize) {
  // A pair a second at 0.5 m/s from the end of the 1.5 m lead-in: two pairs
  // per metre of track, however many strips of whatever length.
  for (const auto& [lines, length] : {std::pair{3, 6.0}, {6, 12.0}}) {
    SimulateOptions o;
    o.out = (testing::FreshDir("Simulate.Strips") / "m").string();
    o.preset = "tiny";
    o.lines = lines;
    o.line_length_m = length;
    o.render_images = false;
    const SimulateSummary s = RunSimulate(o);
    EXPECT_GT(s.path_length_m, lines * length) << lines;
    EXPECT_NEAR(s.num_pairs, 2 * (s.path_length_m - 1.5), 2.0) << lines;
    const YAML::Node info = YAML::LoadFile((fs::path(o.out) / "gt" / "simulation.yaml").string());
    EXPECT_EQ(info["lines"].as<int>(), lines);
    EXPECT_EQ(info["line_length_m"].as<double>(), length);
  }
}

TEST(Simulate, SameSeedSameSurvey) {
  const fs::path dir = testing::FreshDir("Simulate.Determinism");
  SimulateOptions o;
  o.preset = "tiny";
  o.render_images = false;
  o.out = (dir / "a").string();
  RunSimulate(o);
  o.out = (dir / "b").string();
  RunSimulate(o);
  o.out = (dir / "c").string();
  o.seed = 99;
  RunSimulate(o);
  EXPECT_EQ(ReadTextFile(dir / "a" / "nav" / "nav.csv"), ReadTextFile(dir / "b" / "nav" / "nav.csv"));
  EXPECT_EQ(ReadTextFile(dir / "a" / "gt" / "trajectory.csv"), ReadTextFile(dir / "b" / "gt" / "trajectory.csv"));
  EXPECT_NE(ReadTextFile(dir / "a" / "nav" / "nav.csv"), ReadTextFile(dir / "c" / "nav" / "nav.csv"));
}

TEST(Simulate, RefusesToReplaceAFolderItDidNotMake) {
  const fs::path dir = testing::FreshDir("Simulate.Refuse");
  testing::WriteText(dir, "precious.txt", "user data");
  SimulateOptions o;
  o.preset = "tiny";
  o.out = dir.string() + "/";
  testing::ExpectErrorAt([&] { RunSimulate(o); }, dir.string(), "is not a simulated survey");
  EXPECT_EQ(ReadTextFile(dir / "precious.txt"), "user data");
}

TEST(Simulate, OptionsCheck) {
  SimulateOptions o;
  std::string why;
  EXPECT_FALSE(o.Check(&why));  // no --out
  o.out = "x";
  EXPECT_TRUE(o.Check(&why));
  o.ring_cameras = 2;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("ring_cameras: expected 0 (none) or 3..12, found 2"), std::string::npos) << why;
  o.ring_cameras = 5;
  EXPECT_TRUE(o.Check(&why));
  o.preset = "huge";
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("tiny, small, medium or large"), std::string::npos) << why;
  o.preset = "tiny";
  o.lines = 1;  // a lawnmower has at least two strips
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("lines"), std::string::npos) << why;
  o.lines = 0;
  o.line_length_m = 1;
  EXPECT_FALSE(o.Check(&why));
  o.line_length_m = 0;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.threads = -1;
  EXPECT_FALSE(o.Check(&why));
}

}  // namespace
}  // namespace seamap
