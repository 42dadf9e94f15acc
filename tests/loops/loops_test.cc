// `seamap loops` and `seamap optimize` on the tiny simulated survey: the loop
// closures against the true overlaps and relative poses, the loop-closed
// trajectory against the truth and the navigation, the products, and bad
// input.
#include <cmath>
#include <sstream>

#include <map>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/formats/loops.h"
#include "seamap/formats/rig.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"
#include "seamap/formats/pose_graph.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/geometry/rotation.h"
#include "seamap/loops/loops.h"
#include "seamap/graph/mission_graph.h"
#include "seamap/optimize/optimize.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

nlohmann::json Evaluate(const fs::path& out, const std::string& trajectory) {
  EvaluateOptions e;
  e.gt = (testing::TinySurvey() / "gt").string();
  e.products = (out / "products").string();
  e.trajectory = trajectory;
  return RunEvaluate(e);
}

TEST(Loops, TinySurveyLoopsAreTrueAndTheTrajectoryIsLoopClosed) {
  const fs::path out = testing::TinyThrough("Loops.Tiny", "odometry");
  const LoopSummary s = RunLoops(LoopOptions{}, Workspace(out));
  EXPECT_GT(s.hypotheses, 0);
  RunOptimize(OptimizeOptions{}, Workspace(out));
  const nlohmann::json j = Evaluate(out, "");
  ASSERT_EQ(j["trajectory_file"], "trajectory.csv");
  const nlohmann::json& loops = j["loops"];
  // The tiny survey's cross line and second strip revisit the first: 77
  // non-consecutive pairs overlap by 30 % or more.
  EXPECT_GT(loops["true_overlapping_pairs"].get<int>(), 50);
  EXPECT_EQ(loops["true_overlapping_tested"], loops["true_overlapping_pairs"]) << loops.dump(1);
  EXPECT_GE(loops["recall"].get<double>(), 0.9) << loops.dump(1);
  EXPECT_EQ(loops["false_accepted"].get<int>(), 0) << loops.dump(1);
  EXPECT_LT(loops["translation_rms_m"].get<double>(), 0.03) << loops.dump(1);
  // Loop-closed: the shape within 5 mm, 10x better than the navigation's.
  const double closed = j["trajectory"]["ate_aligned"]["rms_m"].get<double>();
  const double nav = Evaluate(out, "trajectory_navigation.csv")["trajectory"]["ate_aligned"]["rms_m"].get<double>();
  EXPECT_LT(closed, 0.005);
  EXPECT_LT(closed, 0.1 * nav) << "navigation " << nav;
  // The poses' covariances are of the right size (one survey: a loose band).
  const double nees = j["pose_consistency"]["mean_nees_per_dof"].get<double>();
  EXPECT_GT(nees, 0.25);
  EXPECT_LT(nees, 2.0);

  // The products: the graph opens as g2o with every pose, the trajectory has
  // every pair with its sigmas.
  const ProductFiles products = Workspace(out).Products();
  const PoseGraph g = ReadG2o(products.Graph().string());
  EXPECT_EQ(g.vertices.size(), 35u);
  EXPECT_GE(g.edges.size(), 34u + static_cast<size_t>(s.accepted));
  const auto rows = ReadTrajectoryCsv(products.TrajectoryCsv().string());
  ASSERT_EQ(rows.size(), 35u);
  for (const TrajectoryRow& r : rows) {
    EXPECT_TRUE(r.has_geodetic);
    EXPECT_GT(r.sigma[0], 0);
    EXPECT_LT(r.sigma[0], 2.0);
  }
  EXPECT_TRUE(fs::exists(products.TrajectoryGeojson()));

  // The sparse points in the PLY, offset back into UTM, lie on the true
  // seafloor (the simulator's DEM) once the survey's horizontal georeference
  // error (the fixes': the mean offset of the vehicle track from the truth) is
  // taken out.
  const auto truth = ReadTrajectoryCsv((testing::TinySurvey() / "gt" / "trajectory.csv").string());
  const UtmZone zone = UtmZoneOf(rows.front().latitude_deg, rows.front().longitude_deg);
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < rows.size(); ++k) {
    shift += (GeodeticToUtm(rows[k].latitude_deg, rows[k].longitude_deg, zone) -
              GeodeticToUtm(truth[k].latitude_deg, truth[k].longitude_deg, zone)) /
             static_cast<double>(rows.size());
  }
  using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;
  Mesh mesh;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(mesh, products.SparsePly().string()));
  ASSERT_GT(mesh.n_vertices(), 500u);
  const nlohmann::json georef = nlohmann::json::parse(ReadTextFile(products.SparseGeoref()));
  EXPECT_EQ(georef["crs"], "EPSG:32755");
  const GeoRaster dem = ReadGeoTiff((testing::TinySurvey() / "gt" / "dem.tif").string());
  double sum2 = 0;
  int count = 0;
  for (const auto& v : mesh.vertices()) {
    const auto p = mesh.point(v);
    const double e = p[0] + georef["offset_m"][0].get<double>() - shift.x();
    const double n = p[1] + georef["offset_m"][1].get<double>() - shift.y();
    const double truth = dem.Sample(0, e, n);
    if (!std::isfinite(truth)) continue;
    sum2 += std::pow(p[2] + georef["offset_m"][2].get<double>() - truth, 2);
    ++count;
  }
  ASSERT_GT(count, 0.9 * mesh.n_vertices());
  EXPECT_LT(std::sqrt(sum2 / count), 0.01) << "vertical RMS against the true DEM over " << count << " points";

  // COLMAP's model: every 2-D observation is where its 3-D point projects
  // through its image's pose (camera from world) and camera (COLMAP's pixel
  // convention: OpenCV's + 0.5).
  const RigFile rig = ReadRigFile(Workspace(out).Ingest().Rig().string());
  std::map<int, std::pair<Rigid3, std::vector<Eigen::Vector2d>>> images;
  {
    std::istringstream in(ReadTextFile(products.SparseDir() / "images.txt"));
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream head(line);
      int id = 0, camera = 0;
      double qw, qx, qy, qz, tx, ty, tz;
      std::string name;
      head >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera >> name;
      std::getline(in, line);
      std::istringstream obs(line);
      std::vector<Eigen::Vector2d> xy;
      double x, y;
      long point;
      while (obs >> x >> y >> point) xy.emplace_back(x, y);
      images[id] = {Rigid3(Eigen::Quaterniond(qw, qx, qy, qz), Eigen::Vector3d(tx, ty, tz)), xy};
      EXPECT_EQ(camera, id % 2 == 1 ? 1 : 2);
    }
  }
  EXPECT_EQ(images.size(), 70u);
  std::istringstream points(ReadTextFile(products.SparseDir() / "points3D.txt"));
  std::string line;
  double worst = 0;
  int observations = 0;
  while (std::getline(points, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream p(line);
    long id;
    double x, y, z, error;
    int r, g, b;
    p >> id >> x >> y >> z >> r >> g >> b >> error;
    int image, index;
    while (p >> image >> index) {
      const auto& [pose, xy] = images.at(image);
      const PinholeCamera& camera = image % 2 == 1 ? rig.stereo.left : rig.stereo.right;
      const Eigen::Vector2d projected = camera.Project(pose * Eigen::Vector3d(x, y, z)) + Eigen::Vector2d(0.5, 0.5);
      worst = std::max(worst, (projected - xy.at(index)).norm());
      ++observations;
    }
  }
  EXPECT_GT(observations, 2000);
  EXPECT_LT(worst, 1.0) << "px";
}

TEST(Loops, AppearanceOnlyCandidatesFindTrueLoops) {
  // As for a mission whose navigation cannot be trusted: candidates from the
  // bag of visual words alone.
  const fs::path out = testing::TinyThrough("Loops.Appearance", "odometry");
  LoopOptions o;
  o.footprint_candidates = false;
  o.appearance_candidates = 10;
  RunLoops(o, Workspace(out));
  RunOptimize(OptimizeOptions{}, Workspace(out));
  const nlohmann::json j = Evaluate(out, "");
  const nlohmann::json& loops = j["loops"];
  ASSERT_TRUE(loops["by_source"].contains("appearance")) << loops.dump(1);
  EXPECT_FALSE(loops["by_source"].contains("footprint"));
  EXPECT_EQ(loops["false_accepted"].get<int>(), 0) << loops.dump(1);
  EXPECT_GE(loops["recall"].get<double>(), 0.5) << loops.dump(1);
  EXPECT_LT(j["trajectory"]["ate_aligned"]["rms_m"].get<double>(), 0.005);
}

TEST(Loops, DeterministicForASeedWhateverTheThreads) {
  const fs::path out = testing::TinyThrough("Loops.Deterministic", "odometry");
  LoopOptions one;
  one.threads = 1;
  RunLoops(one, Workspace(out));
  const std::string first = ReadTextFile(Workspace(out).Products().Loops());
  const std::string first_tracks = ReadTextFile(Workspace(out).Loops().Tracks());
  RunLoops(LoopOptions{}, Workspace(out));
  EXPECT_EQ(ReadTextFile(Workspace(out).Products().Loops()), first);
  EXPECT_EQ(ReadTextFile(Workspace(out).Loops().Tracks()), first_tracks);
}

// The bundle adjustment takes the loops' inlier points in place of their
// edges, and with ba_refine_rig recovers a rig whose rotation is 0.1 deg off.
TEST(Loops, BundleAdjustmentTakesTheLoopPointsAndRefinesTheRig) {
  const fs::path out = testing::TinyThrough("Loops.Bundle", "odometry");
  const LoopSummary s = RunLoops(LoopOptions{}, Workspace(out));
  MissionGraphInput input = LoadMissionGraphInput(Workspace(out), true, true);
  ASSERT_FALSE(input.loop_tracks.empty());
  std::map<int64_t, std::set<int>> seen;
  for (const TrackObservation& o : input.loop_tracks) seen[o.track].insert(o.pair);
  std::set<std::pair<int, int>> accepted;
  for (const LoopClosure& l : input.loops) {
    if (l.accepted) accepted.insert({l.from, l.to});
  }
  for (const auto& [track, pairs] : seen) {
    ASSERT_EQ(pairs.size(), 2u) << "loop track " << track;
    EXPECT_TRUE(accepted.count({*pairs.begin(), *pairs.rbegin()})) << "loop track " << track;
  }
  const RigFile truth = ReadRigFile(Workspace(out).Ingest().Rig().string());
  auto rotation_error_deg = [&](const Rigid3& r) {
    return RotationVector(Eigen::Matrix3d(r.RotationMatrix() * truth.stereo.right_from_left.RotationMatrix().transpose()))
               .norm() * 180 / M_PI;
  };
  OptimizeOptions edges;
  edges.bundle.enabled = false;
  const MissionGraphResult start = OptimizeMissionGraph(edges, input, {}, nullptr, "tiny");
  OptimizeOptions bundle;
  const MissionGraphResult fixed = OptimizeMissionGraph(bundle, input, start.world_from_vehicle, nullptr, "tiny");
  EXPECT_EQ(fixed.loops_in_bundle, s.accepted);
  bool loop_factors = false;
  for (const auto& f : fixed.factors) loop_factors = loop_factors || (f.type == "loop reprojection" && f.count > 1000);
  EXPECT_TRUE(loop_factors);
  EXPECT_LT(fixed.reprojection_rms_px, 0.2);

  // The rig turned by 0.1 deg about its baseline's normal (a disparity error).
  const Eigen::Vector3d axis = truth.stereo.right_from_left.translation.normalized().cross(Eigen::Vector3d::UnitZ()).normalized();
  input.rig.right_from_left.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * M_PI / 180, axis)) * truth.stereo.right_from_left.rotation;
  ASSERT_NEAR(rotation_error_deg(input.rig.right_from_left), 0.1, 1e-9);
  const MissionGraphResult off = OptimizeMissionGraph(bundle, input, start.world_from_vehicle, nullptr, "tiny");
  bundle.bundle.refine_rig = true;
  const MissionGraphResult refined = OptimizeMissionGraph(bundle, input, start.world_from_vehicle, nullptr, "tiny");
  // Toe-in is the rig's least observable angle over a level seafloor: the
  // tiny survey (fx 300 px) pins it to about 0.01 deg.
  EXPECT_LT(rotation_error_deg(refined.right_from_left), 0.02);
  EXPECT_NEAR(refined.right_from_left.translation.norm(), truth.stereo.right_from_left.translation.norm(), 1e-9)
      << "the baseline's length holds the scale";
  // The poses against those with the true rig: the refined rig's far closer.
  auto worst = [&](const MissionGraphResult& r) {
    double w = 0;
    for (size_t k = 0; k < fixed.world_from_vehicle.size(); ++k) {
      w = std::max(w, (r.world_from_vehicle[k].translation - fixed.world_from_vehicle[k].translation).norm());
    }
    return w;
  };
  EXPECT_GT(worst(off), 0.05) << "m: a 0.1 deg toe-in error matters";
  EXPECT_LT(worst(refined), 0.2 * worst(off)) << "m";
}

TEST(Loops, BadLoopTableIsNamedWithItsLine) {
  const fs::path out = testing::TinyThrough("Loops.Bad", "odometry");
  const fs::path table = Workspace(out).Products().Loops();
  fs::remove(table);
  fs::remove(Workspace(out).Products().TrajectoryCsv());
  // No loop table: the file is named.
  testing::ExpectErrorAt([&] { RunOptimize(OptimizeOptions{}, Workspace(out)); }, table.string(), "");
  // A row whose pairs are reversed: the line is named.
  RunLoops(LoopOptions{}, Workspace(out));
  std::vector<std::string> lines;
  {
    std::istringstream in(ReadTextFile(table));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_GT(lines.size(), 4u);
  const size_t comma = lines[3].find(',', lines[3].find(',') + 1);
  lines[3] = "9,2" + lines[3].substr(comma);
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  testing::WriteText(table.parent_path(), table.filename().string(), text);
  testing::ExpectErrorAt([&] { RunOptimize(OptimizeOptions{}, Workspace(out)); }, testing::At(table, 4),
                         "expected 0 <= from < to");
  EXPECT_FALSE(fs::exists(Workspace(out).Products().TrajectoryCsv())) << "nothing half-written";
}

}  // namespace
}  // namespace seamap
