#include "seamap/optimize/optimize.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/LU>

#include "bridge.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/timer.h"
#include "seamap/core/stage.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_graph.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/sparse_model.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// (r, t) of the vehicle (world-frame left rotation perturbation) to the
// prior state (north, east, depth, roll, pitch, heading).
Matrix6d StateCovariance(const Matrix6d& c, const Eigen::Vector3d& rpy) {
  Matrix6d k = Matrix6d::Zero();
  k.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity();
  k.bottomLeftCorner<3, 3>() = WorldRotationFromEulerRates(rpy).inverse();
  return k * c * k.transpose();
}

// g2o's information over (dt, dq_vec) of the error Z^-1 (Xi^-1 Xj) from a
// covariance over (r, t) with the rotation perturbed on the left: r = 2 R_Z dq,
// t = R_Z dt.
Matrix6d G2oInformation(const Matrix6d& covariance, const Rigid3& measured) {
  const Eigen::Matrix3d r = measured.RotationMatrix();
  Matrix6d m = Matrix6d::Zero();
  m.topRightCorner<3, 3>() = 2 * r;
  m.bottomLeftCorner<3, 3>() = r;
  const Matrix6d information = covariance.inverse();
  return m.transpose() * information * m;
}

// A loop that the graph scaled down keeps its edge (under DCS): its points
// stay out of the adjustment. `input` less the loop tracks of the accepted
// loops whose weight (`loop_weight`, per accepted loop) is below 0.5.
MissionGraphInput WithoutDoubtfulLoopTracks(const MissionGraphInput& input, const std::vector<double>& loop_weight) {
  MissionGraphInput bundle = input;
  std::set<std::pair<int, int>> doubtful;
  int rank = 0;
  for (const LoopClosure& l : input.loops) {
    if (l.accepted && loop_weight[rank++] < 0.5) doubtful.insert({l.from, l.to});
  }
  if (doubtful.empty()) return bundle;
  std::map<int64_t, std::set<int>> seen;
  for (const TrackObservation& o : input.loop_tracks) seen[o.track].insert(o.pair);
  bundle.loop_tracks.clear();
  for (const TrackObservation& o : input.loop_tracks) {
    const std::set<int>& s = seen[o.track];
    if (!doubtful.count({*s.begin(), *s.rbegin()})) bundle.loop_tracks.push_back(o);
  }
  return bundle;
}

// The graph of edges first; the bundle adjustment (when enabled and there are
// tracks) starts from its poses (the tracks' points triangulated there). The
// result's solve time and iterations sum both solves'.
MissionGraphResult OptimizeGraphThenBundle(const OptimizeOptions& options, const MissionGraphInput& input,
                                           const std::string& source) {
  OptimizeOptions edges_only = options;
  edges_only.bundle.enabled = false;
  MissionGraphResult g = OptimizeMissionGraph(edges_only, input, {}, nullptr, source);
  if (!options.bundle.enabled || input.tracks.empty()) return g;
  const double graph_s = g.solve_s + g.covariance_s;
  const int graph_iterations = g.iterations;
  const MissionGraphInput bundle = WithoutDoubtfulLoopTracks(input, g.loop_weight);
  g = OptimizeMissionGraph(options, bundle, g.world_from_vehicle, nullptr, source);
  g.solve_s += graph_s;
  g.iterations += graph_iterations;
  return g;
}

// The trajectory product and the poses' full covariances, per pair.
struct TrajectoryProduct {
  std::vector<TrajectoryRow> rows;
  std::vector<PosePrior> poses;
};

// From the optimised graph `g`; the vehicle columns only with `navigation`,
// the geodetic ones only with a `frame` (may be null).
TrajectoryProduct TrajectoryOf(const MissionGraphInput& input, const MissionGraphResult& g, bool navigation,
                               const LocalNedFrame* frame) {
  const int n = static_cast<int>(input.priors.size());
  TrajectoryProduct product;
  product.rows.resize(n);
  product.poses.resize(n);
  for (int k = 0; k < n; ++k) {
    const Rigid3& v = g.world_from_vehicle[k];
    TrajectoryRow& r = product.rows[k];
    r.time_s = input.priors[k].time_s;
    r.left = fs::path(input.pairs[k].left).filename().string();
    r.has_camera = true;
    r.world_from_camera = v * input.vehicle_from_camera[k];
    PosePrior& p = product.poses[k];
    p = input.priors[k];
    p.position_ned_m = v.translation;
    p.rpy_rad = RollPitchHeadingFromRotation(v.RotationMatrix());
    p.covariance = StateCovariance(g.covariance[k], p.rpy_rad);
    if (!navigation) continue;
    r.has_vehicle = true;
    r.position_ned_m = v.translation;
    r.rpy_rad = p.rpy_rad;
    r.sigma = p.covariance.diagonal().cwiseMax(0).cwiseSqrt();
    SetGeodetic(frame, &r);
  }
  return product;
}

// The graph of the left cameras (`rows`' poses) for g2o tools: odometry, loop
// closures and the dead-reckoning increments (the absolute navigation factors
// have no g2o record); without `navigation`, vertex 0 fixed.
PoseGraph CameraPoseGraph(const OptimizeOptions& options, const MissionGraphInput& input,
                          const std::vector<TrajectoryRow>& rows, bool navigation) {
  const int n = static_cast<int>(input.priors.size());
  PoseGraph graph;
  graph.dimension = 3;
  for (int k = 0; k < n; ++k) graph.vertices.push_back({k, rows[k].world_from_camera});
  auto add_edge = [&](int from, int to, const Rigid3& t, const Matrix6d& cov) {
    graph.edges.push_back({from, to, t, G2oInformation(cov, t)});
  };
  for (const OdometryEdge& e : input.odometry) {
    if (e.status == EdgeStatus::kOk) add_edge(e.from, e.to, e.to_in_from, e.covariance);
  }
  for (const LoopClosure& l : input.loops) {
    if (l.accepted) add_edge(l.from, l.to, l.to_in_from, l.covariance);
  }
  if (!navigation) {
    graph.fixed.push_back(0);
    return graph;
  }
  for (int k = 0; k + 1 < n; ++k) {
    const Rigid3 step = input.priors[k].WorldFromVehicle().Inverse() * input.priors[k + 1].WorldFromVehicle();
    Rigid3 camera_step;
    Matrix6d camera_cov;
    RelativeCameraPose(Rigid3(), step, input.vehicle_from_camera[k], input.vehicle_from_camera[k + 1], Matrix6d::Zero(),
                       DeadReckoningCovariance(options, step), Matrix6d::Zero(), &camera_step, &camera_cov);
    add_edge(k, k + 1, camera_step, camera_cov);
  }
  return graph;
}

// Colours each point of `model` from the left image of its first
// observation; `first_seen`: per pair, the points first observed there.
void ColourPoints(const std::vector<ImagePair>& pairs, const std::map<int, std::vector<size_t>>& first_seen,
                  SparseModel* model) {
  for (const auto& [pair, which] : first_seen) {
    const cv::Mat image = cv::imread(pairs[pair].left, cv::IMREAD_COLOR);
    if (image.empty()) throw IoError(pairs[pair].left, "cannot read the image");
    for (size_t m : which) {
      const Eigen::Vector2d& px = model->points[m].track.front().left_px;
      const int u = std::clamp(static_cast<int>(std::lround(px.x())), 0, image.cols - 1);
      const int v = std::clamp(static_cast<int>(std::lround(px.y())), 0, image.rows - 1);
      const cv::Vec3b bgr = image.at<cv::Vec3b>(v, u);
      model->points[m].rgb = {bgr[2], bgr[1], bgr[0]};
    }
  }
}

// The sparse model: the pairs' cameras (`rows`' poses) and the
// bundle-adjusted points of `g`, each coloured from the left image of its
// first observation.
SparseModel SparseModelOf(const MissionGraphInput& input, const MissionGraphResult& g,
                          const std::vector<TrajectoryRow>& rows) {
  const int n = static_cast<int>(input.priors.size());
  const std::vector<ImagePair>& pairs = input.pairs;
  SparseModel model;
  model.rig = input.rig;
  model.rig.right_from_left = g.right_from_left;
  for (int k = 0; k < n; ++k) {
    model.images.push_back({fs::path(pairs[k].left).filename().string(), fs::path(pairs[k].right).filename().string(),
                            rows[k].world_from_camera});
  }
  model.points.resize(g.points.size());
  std::vector<double> error_sum(g.points.size(), 0.0);
  for (size_t m = 0; m < g.points.size(); ++m) model.points[m].world = g.points[m];
  for (size_t q = 0; q < g.point_observations.size(); ++q) {
    const auto& o = g.point_observations[q];
    model.points[o.point].track.push_back({o.pair, o.px.head<2>(), o.px.tail<2>()});
    error_sum[o.point] += g.reprojection_errors_px[q];
  }
  std::map<int, std::vector<size_t>> first_seen;
  for (size_t m = 0; m < model.points.size(); ++m) {
    SparseModel::Point& p = model.points[m];
    if (!p.track.empty()) {
      p.error_px = error_sum[m] / p.track.size();
      first_seen[p.track.front().pair].push_back(m);
    }
  }
  ColourPoints(pairs, first_seen, &model);
  return model;
}

// PLY coordinates less a round offset near the survey (float32 keeps
// millimetres): the UTM kilometre below the first camera; zero without a
// `frame` (may be null).
Eigen::Vector3d PlyOffset(const LocalNedFrame* frame, const TrajectoryRow& first, const MissionInfo& info) {
  if (!frame) return Eigen::Vector3d::Zero();
  const GeodeticPoint o = frame->ToGeodetic(first.world_from_camera.translation);
  const Eigen::Vector2d en = GeodeticToUtm(o.latitude_deg, o.longitude_deg, info.utm);
  return Eigen::Vector3d(std::floor(en.x() / 1000) * 1000, std::floor(en.y() / 1000) * 1000, 0.0);
}

// How far the refined rig (`refined`: right_from_left) turned from the given
// one: its rotation and its baseline's direction (deg).
struct RigChange {
  double rotation_deg = 0, direction_deg = 0;
};

RigChange RigChangeOf(const Rigid3& refined, const Rigid3& given) {
  RigChange change;
  change.rotation_deg =
      RotationVector(Eigen::Matrix3d(refined.RotationMatrix() * given.RotationMatrix().transpose())).norm() * 180.0 /
      M_PI;
  change.direction_deg =
      std::acos(std::clamp(refined.translation.normalized().dot(given.translation.normalized()), -1.0, 1.0)) * 180.0 /
      M_PI;
  return change;
}

// The reprojection errors' histogram (the larger of the pair's two images),
// 0.02 px bins to 1 px; an empty array without errors.
nlohmann::json ReprojectionHistogram(const std::vector<double>& errors_px) {
  nlohmann::json histogram = nlohmann::json::array();
  if (!errors_px.empty()) {
    std::vector<int> bins(51, 0);
    for (double e : errors_px) ++bins[std::min<size_t>(50, static_cast<size_t>(e / 0.02))];
    histogram = bins;
  }
  return histogram;
}

// The stage manifest: inputs, outputs, effective options and the summary of
// the optimisation `g` (with `summary`'s counts and wall time).
StageManifest OptimizeManifest(const OptimizeOptions& options, const Workspace& workspace,
                               const MissionGraphInput& input, const MissionGraphResult& g,
                               const OptimizeSummary& summary, const RigChange& rig_change) {
  StageManifest manifest("optimize", workspace.OptimizeInputs(), workspace.OptimizeOutputs(),
                         OptimizeOptions::Table().Values(options));
  nlohmann::json factors = nlohmann::json::array();
  for (const auto& f : g.factors) {
    factors.push_back({{"type", f.type}, {"count", f.count}, {"dof", f.dof}, {"chi2", f.chi2}});
  }
  const nlohmann::json histogram = ReprojectionHistogram(g.reprojection_errors_px);
  manifest.summary = {{"poses", summary.poses},
                      {"bundle_adjustment", options.bundle.enabled && !input.tracks.empty()},
                      {"points", g.points.size()},
                      {"observations", g.observations},
                      {"observations_dropped", g.observations_dropped},
                      {"reprojection_rms_px", g.reprojection_rms_px},
                      {"loops", summary.loops},
                      {"loops_downweighted", summary.loops_downweighted},
                      {"bridged_pairs", summary.bridged},
                      {"loops_in_bundle", g.loops_in_bundle},
                      {"rig_refined", options.bundle.refine_rig && options.bundle.enabled && !input.tracks.empty()},
                      {"rig_rotation_change_deg", rig_change.rotation_deg},
                      {"rig_baseline_direction_change_deg", rig_change.direction_deg},
                      {"iterations", summary.iterations},
                      {"solve_s", summary.solve_s},
                      {"covariance_s", summary.covariance_s},
                      {"factors", factors},
                      {"reprojection_histogram_px", histogram},
                      {"termination", g.termination},
                      {"trajectory_format_version", kTrajectoryFormatVersion}};
  manifest.wall_time_s = summary.wall_time_s;
  return manifest;
}

// The closing log lines: the factors' chi-square, the bundle adjustment, the
// rig's change and the totals.
void LogOptimizeResults(const OptimizeOptions& options, const MissionGraphResult& g, const OptimizeSummary& summary,
                        const RigChange& rig_change) {
  for (const auto& f : g.factors) {
    spdlog::info("  {}: {} factors, chi-square {:.1f} over {} dof", f.type, f.count, f.chi2, f.dof);
  }
  if (!g.points.empty()) {
    spdlog::info("bundle adjustment: {} points, {} observations ({} dropped), reprojection RMS {:.3f} px; "
                 "{} loops by their points",
                 g.points.size(), g.observations, g.observations_dropped, g.reprojection_rms_px, g.loops_in_bundle);
  }
  if (options.bundle.refine_rig) {
    spdlog::info("rig refined: rotation changed by {:.4f} deg, baseline direction by {:.4f} deg",
                 rig_change.rotation_deg, rig_change.direction_deg);
  }
  spdlog::info("{} poses, {} loop closures ({} scaled down): {} iterations in {:.2f} s, covariances in {:.2f} s",
               summary.poses, summary.loops, summary.loops_downweighted, summary.iterations, summary.solve_s,
               summary.covariance_s);
}

}  // namespace

OptimizeSummary RunOptimize(const OptimizeOptions& options, const Workspace& workspace) {
  const Timer timer = StartStage("optimize", options);
  const IngestFiles ingest = workspace.Ingest();
  const MissionGraphInput input = LoadMissionGraphInput(workspace, true, options.bundle.enabled);
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  const bool navigation = input.priors.front().has_prior;
  const MissionGraphResult g = OptimizeGraphThenBundle(options, input, ingest.dir.string());

  OptimizeSummary summary;
  summary.poses = static_cast<int>(input.priors.size());
  summary.iterations = g.iterations;
  summary.solve_s = g.solve_s;
  summary.covariance_s = g.covariance_s;
  for (const LoopClosure& l : input.loops) summary.loops += l.accepted ? 1 : 0;
  for (double w : g.loop_weight) summary.loops_downweighted += w < 0.25 ? 1 : 0;

  std::unique_ptr<LocalNedFrame> frame;
  if (info.georeferenced) frame = std::make_unique<LocalNedFrame>(info.origin);
  const TrajectoryProduct trajectory = TrajectoryOf(input, g, navigation, frame.get());
  const PoseGraph graph = CameraPoseGraph(options, input, trajectory.rows, navigation);
  const SparseModel model = SparseModelOf(input, g, trajectory.rows);
  const Eigen::Vector3d offset = PlyOffset(frame.get(), trajectory.rows.front(), info);

  workspace.CreateDirectories();
  const OptimizeFiles files = workspace.Optimize();
  StagingDir staging(files.dir);
  const OptimizeFiles staged{staging.path()};
  const ProductFiles products = workspace.Products();
  AtomicFile csv(products.TrajectoryCsv()), geojson(products.TrajectoryGeojson()), g2o(products.Graph());
  WritePosePriors(trajectory.poses, staged.Poses().string());
  RigFile rig = ReadRigFile(ingest.Rig().string());
  rig.stereo.right_from_left = g.right_from_left;
  WriteRigFile(rig, staged.Rig().string());
  // The product also has a row for each pair ingest skipped, bridged by the navigation.
  // (The navigation at the sensor rate is read only when there is something to bridge.)
  const std::vector<SkippedPair> skipped = ReadSkippedPairs(ingest.SkippedImages().string());
  const std::vector<TrajectoryRow> product_rows = WithBridgedPairs(
      trajectory.rows,
      navigation && !skipped.empty() ? ReadPosePriors(ingest.Navigation().string()) : std::vector<PosePrior>{},
      skipped, options, rig.vehicle_from_camera, frame.get());
  summary.bridged = static_cast<int>(product_rows.size() - trajectory.rows.size());
  WriteTrajectoryCsv(product_rows, csv.temp_path().string());
  WriteTrajectoryGeojson(product_rows, info.name, geojson.temp_path().string());
  WriteG2o(graph, g2o.temp_path().string());
  WriteColmapText(model, products.SparseDir());
  WriteSparsePly(model, frame.get(), info.utm, offset, products.SparsePly(), products.SparseGeoref());
  summary.wall_time_s = timer.ElapsedSeconds();

  const RigChange rig_change = RigChangeOf(g.right_from_left, input.rig.right_from_left);
  WriteStageManifest(OptimizeManifest(options, workspace, input, g, summary, rig_change), staged.Manifest());
  staging.Commit();
  csv.Commit();
  geojson.Commit();
  g2o.Commit();
  LogOptimizeResults(options, g, summary, rig_change);
  return summary;
}

}  // namespace seamap
