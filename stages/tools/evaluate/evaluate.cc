#include "seamap/evaluate/evaluate.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <map>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dem_metrics.h"
#include "mesh_metrics.h"
#include "seamap/camera/disparity_scores.h"
#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/camera/footprint.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/loops.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/formats/workspace.h"
#include "seamap/geometry/rotation.h"

namespace seamap {

const OptionTable& EvaluateOptions::Table() {
  static const OptionTable table = OptionTable("evaluate", "metrics of the products against ground truth", {
      {"segment", &EvaluateOptions::segment_m, "m", Range::Above(0), 10.0,
       "relative pose error (rpe) per this distance travelled"},
      {"loop_min_overlap", &EvaluateOptions::loop_min_overlap, "", Range::Closed(0, 1), 0.3,
       "loop closures: the true footprint overlap (of the smaller footprint) that makes a pair overlapping"},
      {"disparity_gt_scale", &EvaluateOptions::disparity_gt_scale, "", Range::Above(0), 1.0,
       "with --disparity: an integer ground truth's disparity is value / scale (Middlebury 2003: 4)"},
  });
  return table;
}

EvaluateOptions::EvaluateOptions() { Table().SetDefaults(this); }
// The paths and the KITTI lengths are the command line's, not the table's.
bool EvaluateOptions::Check(std::string* why) const {
  if (!disparity.empty() || !disparity_gt.empty()) {
    if (disparity.empty() || disparity_gt.empty()) return *why = "--disparity and --disparity-gt go together", false;
  } else {
    if (gt.empty() && kitti_poses.empty()) return *why = "--gt or --kitti-poses: ground truth is required", false;
    if (kitti_lengths_m.empty() ||
        !std::all_of(kitti_lengths_m.begin(), kitti_lengths_m.end(), [](double l) { return l > 0; })) {
      return *why = "--kitti-lengths: expected positive lengths in metres", false;
    }
    if (products.empty()) return *why = "--products: the products folder is required", false;
  }
  return Table().Check(*this, why);
}

namespace {

struct Stats {
  double sum2 = 0, max = 0;
  int n = 0;
  void Add(double e) {
    sum2 += e * e;
    max = std::max(max, e);
    ++n;
  }
  double Rms() const { return n ? std::sqrt(sum2 / n) : 0.0; }
  nlohmann::json Json() const { return {{"rms_m", Rms()}, {"max_m", max}, {"count", n}}; }
};

nlohmann::json TrajectoryMetrics(const std::vector<TrajectoryRow>& gt, const std::vector<TrajectoryRow>& est,
                                 double segment_m) {
  std::map<std::string, const TrajectoryRow*> by_name;
  for (const TrajectoryRow& r : est) by_name[r.left] = &r;
  std::vector<const TrajectoryRow*> g, e;
  int unmatched = 0;
  // The pairs skipped for a bad image, bridged by the navigation: scored apart.
  Stats bridged;
  double bridged_nees = 0;
  for (const TrajectoryRow& r : gt) {
    auto it = by_name.find(r.left);
    if (it == by_name.end() || !it->second->has_camera || !r.has_camera) {
      ++unmatched;
      continue;
    }
    if (it->second->bridged) {
      const Eigen::Vector3d d = it->second->position_ned_m - r.position_ned_m;
      bridged.Add(d.norm());
      bridged_nees += std::pow(d.x() / it->second->sigma[0], 2) + std::pow(d.y() / it->second->sigma[1], 2);
      continue;
    }
    g.push_back(&r);
    e.push_back(it->second);
  }
  nlohmann::json out = {{"pairs", g.size()}, {"pairs_without_estimate", unmatched}};
  if (bridged.n > 0) {
    out["bridged"] = bridged.Json();
    out["bridged"]["mean_nees_per_dof"] = bridged_nees / bridged.n / 2.0;
  }
  if (g.size() < 3) return out;

  // Absolute error of the left-camera positions, raw and after the best rigid alignment.
  Stats raw, horizontal, vertical, aligned;
  Eigen::Matrix3Xd src(3, g.size()), dst(3, g.size());
  for (size_t i = 0; i < g.size(); ++i) {
    const Eigen::Vector3d d = e[i]->world_from_camera.translation - g[i]->world_from_camera.translation;
    raw.Add(d.norm());
    horizontal.Add(d.head<2>().norm());
    vertical.Add(std::abs(d.z()));
    src.col(i) = e[i]->world_from_camera.translation;
    dst.col(i) = g[i]->world_from_camera.translation;
  }
  const Eigen::Matrix4d align = Eigen::umeyama(src, dst, false);
  for (size_t i = 0; i < g.size(); ++i) {
    const Eigen::Vector3d p = align.topLeftCorner<3, 3>() * src.col(i) + align.topRightCorner<3, 1>();
    aligned.Add((p - dst.col(i)).norm());
  }
  out["ate"] = raw.Json();
  out["ate"]["horizontal_rms_m"] = horizontal.Json()["rms_m"];
  out["ate"]["vertical_rms_m"] = vertical.Json()["rms_m"];
  out["ate_aligned"] = aligned.Json();

  // Relative error over segments of `segment_m` travelled (ground-truth path length).
  std::vector<double> length(g.size(), 0.0);
  for (size_t i = 1; i < g.size(); ++i) {
    length[i] = length[i - 1] + (g[i]->world_from_camera.translation - g[i - 1]->world_from_camera.translation).norm();
  }
  Stats rpe_t;
  double pct_sum = 0, rot_sum = 0;
  for (size_t i = 0, j = 0; i < g.size(); ++i) {
    while (j < g.size() && length[j] - length[i] < segment_m) ++j;
    if (j >= g.size()) break;
    const Rigid3 gt_rel = g[i]->world_from_camera.Inverse() * g[j]->world_from_camera;
    const Rigid3 est_rel = e[i]->world_from_camera.Inverse() * e[j]->world_from_camera;
    const Rigid3 err = gt_rel.Inverse() * est_rel;
    const double travelled = length[j] - length[i];
    rpe_t.Add(err.translation.norm());
    pct_sum += 100.0 * err.translation.norm() / travelled;
    rot_sum += err.rotation.angularDistance(Eigen::Quaterniond::Identity()) * 180.0 / M_PI / travelled;
  }
  out["rpe"] = {{"segment_m", segment_m}, {"count", rpe_t.n}};
  if (rpe_t.n > 0) {
    out["rpe"]["translation_rms_m"] = std::sqrt(rpe_t.sum2 / rpe_t.n);
    out["rpe"]["translation_pct"] = pct_sum / rpe_t.n;
    out["rpe"]["rotation_deg_per_m"] = rot_sum / rpe_t.n;
  }

  // Consistency of the stated horizontal sigmas with the vehicle position errors.
  double nees = 0;
  int n_sigma = 0, within_2sigma = 0;
  for (size_t i = 0; i < g.size(); ++i) {
    if (!e[i]->has_vehicle || !g[i]->has_vehicle) continue;
    const double sn = e[i]->sigma[0], se = e[i]->sigma[1];
    if (!(sn > 0 && se > 0)) continue;
    const Eigen::Vector3d d = e[i]->position_ned_m - g[i]->position_ned_m;
    const double q = std::pow(d.x() / sn, 2) + std::pow(d.y() / se, 2);
    nees += q;
    within_2sigma += q <= 6.18 ? 1 : 0;  // chi-square 2 dof, 95.4 %
    ++n_sigma;
  }
  if (n_sigma > 0) {
    out["horizontal_consistency"] = {{"count", n_sigma},
                                     {"mean_nees_per_dof", nees / n_sigma / 2.0},
                                     {"fraction_within_2sigma", static_cast<double>(within_2sigma) / n_sigma}};
  }
  return out;
}

// KITTI devkit: for every first frame and length L, the frame where the
// ground-truth path first reaches L; errors of the relative pose per metre.
nlohmann::json KittiMetrics(const std::vector<Rigid3>& gt, const std::vector<TrajectoryRow>& est,
                            const std::vector<double>& lengths) {
  const size_t n = std::min(gt.size(), est.size());
  std::vector<double> dist(n, 0.0);
  for (size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + (gt[i].translation - gt[i - 1].translation).norm();
  double t_sum = 0, r_sum = 0;
  int count = 0;
  for (size_t first = 0; first < n; ++first) {
    for (double len : lengths) {
      size_t last = first;
      while (last < n && dist[last] - dist[first] < len) ++last;
      if (last >= n) continue;
      const Rigid3 delta_gt = gt[first].Inverse() * gt[last];
      const Rigid3 delta_est = est[first].world_from_camera.Inverse() * est[last].world_from_camera;
      const Rigid3 err = delta_est.Inverse() * delta_gt;
      t_sum += err.translation.norm() / len;
      r_sum += err.rotation.angularDistance(Eigen::Quaterniond::Identity()) / len;
      ++count;
    }
  }
  return {{"lengths_m", lengths},
          {"segments", count},
          {"translation_pct", count ? 100.0 * t_sum / count : 0.0},
          {"rotation_deg_per_m", count ? r_sum / count * 180.0 / M_PI : 0.0},
          {"path_length_m", n ? dist.back() : 0.0}};
}

std::vector<Rigid3> ReadKittiPoses(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open for reading");
  std::vector<Rigid3> poses;
  std::string line;
  long number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    double v[12];
    for (double& x : v) {
      if (!(ss >> x)) throw InputError(path, number, "expected 12 numbers (a row-major 3x4 pose)");
    }
    Eigen::Matrix3d r;
    r << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    poses.emplace_back(r, Eigen::Vector3d(v[3], v[7], v[11]));
  }
  return poses;
}

// Each edge's error against the ground-truth relative motion of its cameras, and its NEES.
nlohmann::json EdgeMetrics(const std::vector<TrajectoryRow>& gt_rows, const std::vector<Rigid3>& gt_kitti,
                           const std::vector<OdometryEdge>& edges) {
  double nees = 0, t2 = 0, r2 = 0;
  int n = 0, ok = 0;
  for (const OdometryEdge& e : edges) {
    if (e.status != EdgeStatus::kOk) continue;
    ++ok;
    Rigid3 a, b;
    if (!gt_kitti.empty()) {
      if (e.to >= static_cast<int>(gt_kitti.size())) continue;
      a = gt_kitti[e.from];
      b = gt_kitti[e.to];
    } else {
      if (e.to >= static_cast<int>(gt_rows.size())) continue;
      a = gt_rows[e.from].world_from_camera;
      b = gt_rows[e.to].world_from_camera;
    }
    const Rigid3 truth = a.Inverse() * b;
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = RotationVector(e.to_in_from.rotation * truth.rotation.inverse());
    d.tail<3>() = e.to_in_from.translation - truth.translation;
    nees += d.dot(e.covariance.ldlt().solve(d));
    t2 += d.tail<3>().squaredNorm();
    r2 += d.head<3>().squaredNorm();
    ++n;
  }
  return {{"count", n},
          {"ok", ok},
          {"edges", edges.size()},
          {"mean_nees_per_dof", n ? nees / n / 6.0 : 0.0},
          {"translation_rms_m", n ? std::sqrt(t2 / n) : 0.0},
          {"rotation_rms_deg", n ? std::sqrt(r2 / n) * 180.0 / M_PI : 0.0}};
}

// Loop closures against the truth: every non-consecutive pair whose true
// footprints (ground-truth cameras over a level seafloor at the pair's DVL
// altitude) overlap by `min_overlap`, how many of them were accepted, and the
// accepted ones' errors. False: a wrong association (true overlap under 5 %)
// or a gross error (over 0.2 m or 5 degrees); inconsistent: an error beyond
// the loop's own covariance (chi-square 6 dof over 22.46, 0.999).
nlohmann::json LoopMetrics(const std::vector<TrajectoryRow>& gt, const std::vector<LoopClosure>& loops,
                           const std::vector<PosePrior>& priors, const RigFile& rig, double min_overlap) {
  const int n = static_cast<int>(std::min(gt.size(), priors.size()));
  const Eigen::Matrix3d k = rig.stereo.left.K();
  std::vector<std::vector<Eigen::Vector2d>> footprint(n);
  for (int i = 0; i < n; ++i) {
    if (!gt[i].has_camera || !gt[i].has_vehicle || !std::isfinite(priors[i].altitude_m)) continue;
    footprint[i] = Footprint(gt[i].world_from_camera, k, rig.stereo.left.width, rig.stereo.left.height,
                             gt[i].position_ned_m.z() + priors[i].altitude_m);
  }
  std::map<std::pair<int, int>, const LoopClosure*> tested;
  for (const LoopClosure& l : loops) tested[{l.from, l.to}] = &l;
  int overlapping = 0, overlapping_tested = 0, overlapping_accepted = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 2; j < n; ++j) {
      if (FootprintOverlap(footprint[i], footprint[j]) < min_overlap) continue;
      ++overlapping;
      auto it = tested.find({i, j});
      if (it == tested.end()) continue;
      ++overlapping_tested;
      overlapping_accepted += it->second->accepted;
    }
  }
  Stats t_err, r_err;
  int accepted = 0, false_loops = 0, inconsistent = 0;
  double nees = 0;
  for (const LoopClosure& l : loops) {
    if (!l.accepted || l.to >= n) continue;
    ++accepted;
    const Rigid3 truth = gt[l.from].world_from_camera.Inverse() * gt[l.to].world_from_camera;
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = RotationVector(Eigen::Matrix3d(l.to_in_from.RotationMatrix() * truth.RotationMatrix().transpose()));
    e.tail<3>() = l.to_in_from.translation - truth.translation;
    t_err.Add(e.tail<3>().norm());
    r_err.Add(e.head<3>().norm() * 180 / M_PI);
    const double chi2 = e.dot(l.covariance.ldlt().solve(e));
    nees += chi2;
    inconsistent += chi2 > 22.46;
    if (FootprintOverlap(footprint[l.from], footprint[l.to]) < 0.05 || e.tail<3>().norm() > 0.2 ||
        e.head<3>().norm() > 5 * M_PI / 180) {
      ++false_loops;
    }
  }
  // Per source: tested, accepted, and how many truly overlapping pairs it proposed.
  nlohmann::json by_source = nlohmann::json::object();
  for (const LoopClosure& l : loops) {
    nlohmann::json& b = by_source[l.source];
    if (b.is_null()) b = {{"tested", 0}, {"accepted", 0}, {"true_overlapping_tested", 0}};
    b["tested"] = b["tested"].get<int>() + 1;
    b["accepted"] = b["accepted"].get<int>() + (l.accepted ? 1 : 0);
    if (l.to < n && FootprintOverlap(footprint[l.from], footprint[l.to]) >= min_overlap) {
      b["true_overlapping_tested"] = b["true_overlapping_tested"].get<int>() + 1;
    }
  }
  return {{"hypotheses", loops.size()},
          {"by_source", by_source},
          {"accepted", accepted},
          {"false_accepted", false_loops},
          {"inconsistent_accepted", inconsistent},
          {"true_overlapping_pairs", overlapping},
          {"true_overlapping_tested", overlapping_tested},
          {"true_overlapping_accepted", overlapping_accepted},
          {"recall", overlapping > 0 ? static_cast<double>(overlapping_accepted) / overlapping : 0.0},
          {"min_overlap", min_overlap},
          {"translation_rms_m", t_err.Rms()},
          {"translation_max_m", t_err.max},
          {"rotation_rms_deg", r_err.Rms()},
          {"mean_nees_per_dof", accepted > 0 ? nees / (6.0 * accepted) : 0.0}};
}

// The optimised vehicle poses' full covariances against their true errors
// over (north, east, depth, roll, pitch, heading).
// The ground-truth rows in the order of the workspace's pairs (ingest's
// images.csv, matched by left image name), which the odometry edges, loops
// and poses index: the pairs ingest skipped leave gaps in the truth's order.
// An error naming images.csv when a pair has no truth.
std::vector<TrajectoryRow> TruthPerPair(const std::vector<TrajectoryRow>& gt, const fs::path& images) {
  if (!fs::exists(images)) return gt;
  std::map<std::string, const TrajectoryRow*> by_name;
  for (const TrajectoryRow& r : gt) by_name[r.left] = &r;
  std::vector<TrajectoryRow> out;
  for (const ImagePair& p : ReadImageList(images.string())) {
    const auto it = by_name.find(fs::path(p.left).filename().string());
    if (it == by_name.end()) {
      throw InputError(images.string(), 0, "pair " + p.left + " has no ground-truth row");
    }
    out.push_back(*it->second);
  }
  return out;
}

nlohmann::json PoseConsistency(const std::vector<TrajectoryRow>& gt, const std::vector<PosePrior>& poses) {
  double nees = 0;
  int count = 0;
  for (size_t i = 0; i < std::min(gt.size(), poses.size()); ++i) {
    if (!gt[i].has_vehicle) continue;
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = poses[i].position_ned_m - gt[i].position_ned_m;
    for (int a = 0; a < 3; ++a) e[3 + a] = WrapAngle(poses[i].rpy_rad[a] - gt[i].rpy_rad[a]);
    nees += e.dot(poses[i].covariance.ldlt().solve(e));
    ++count;
  }
  return {{"poses", count}, {"mean_nees", count ? nees / count : 0.0}, {"mean_nees_per_dof", count ? nees / (6.0 * count) : 0.0}};
}

}  // namespace

nlohmann::json RunEvaluate(const EvaluateOptions& options) {
  CheckOptionsOrThrow(options);
  if (!options.disparity.empty()) {
    const cv::Mat estimate = ReadDisparity(options.disparity);
    const cv::Mat truth = ReadDisparity(options.disparity_gt, options.disparity_gt_scale);
    const cv::Mat truth_right =
        options.disparity_gt_right.empty() ? cv::Mat() : ReadDisparity(options.disparity_gt_right, options.disparity_gt_scale);
    if (truth.size() != estimate.size()) {
      throw InputError(options.disparity_gt, 0,
                       fmt::format("{}x{} ground truth for a {}x{} disparity map", truth.cols, truth.rows,
                                   estimate.cols, estimate.rows));
    }
    const DisparityScores s = ScoreDisparity(estimate, truth, truth_right);
    return {{"disparity",
             {{"known", s.known},
              {"estimated", s.estimated},
              {"density", s.density},
              {"bad1", s.bad1},
              {"bad2", s.bad2},
              {"mean_abs_error_px", s.mean_abs_error_px}}}};
  }
  // Absolute, without a trailing separator: its parent is the workspace.
  fs::path products_dir = fs::absolute(options.products).lexically_normal();
  if (products_dir.filename().empty()) products_dir = products_dir.parent_path();
  const ProductFiles products{products_dir};
  const fs::path trajectory =
      !options.trajectory.empty()                   ? products.dir / options.trajectory
      : fs::exists(products.TrajectoryCsv())        ? products.TrajectoryCsv()
                                                    : products.TrajectoryNavigationCsv();
  if (!fs::exists(trajectory)) throw IoError(trajectory.string(), "trajectory product not found");
  const std::vector<TrajectoryRow> est = ReadTrajectoryCsv(trajectory.string());
  nlohmann::json result;
  std::vector<TrajectoryRow> gt_rows;
  std::vector<Rigid3> gt_kitti;
  if (!options.kitti_poses.empty()) {
    gt_kitti = ReadKittiPoses(options.kitti_poses);
    if (gt_kitti.size() < est.size()) {
      throw InputError(options.kitti_poses, 0,
                       fmt::format("{} poses for {} pairs in {}", gt_kitti.size(), est.size(), trajectory.string()));
    }
    result["kitti"] = KittiMetrics(gt_kitti, est, options.kitti_lengths_m);
  } else {
    const GroundTruthFiles gt{options.gt};
    if (!fs::exists(gt.Trajectory())) throw IoError(gt.Trajectory().string(), "ground-truth trajectory not found");
    gt_rows = ReadTrajectoryCsv(gt.Trajectory().string());
    result["trajectory"] = TrajectoryMetrics(gt_rows, est, options.segment_m);
  }
  result["trajectory_file"] = trajectory.filename().string();
  const Workspace workspace(products.dir.parent_path());
  if (!gt_rows.empty()) gt_rows = TruthPerPair(gt_rows, workspace.Ingest().Images());
  const OdometryFiles odometry = workspace.Odometry();
  if (fs::exists(odometry.Edges())) {
    result["odometry_edges"] = EdgeMetrics(gt_rows, gt_kitti, ReadOdometryEdges(odometry.Edges().string()));
  }
  if (!gt_rows.empty() && fs::exists(products.Loops()) && fs::exists(workspace.Ingest().PosePriors())) {
    result["loops"] = LoopMetrics(gt_rows, ReadLoopClosures(products.Loops().string()),
                                  ReadPosePriors(workspace.Ingest().PosePriors().string()),
                                  ReadRigFile(workspace.Ingest().Rig().string()), options.loop_min_overlap);
  }
  if (!gt_rows.empty() && trajectory == products.TrajectoryCsv() && fs::exists(workspace.Optimize().Poses())) {
    result["pose_consistency"] = PoseConsistency(gt_rows, ReadPosePriors(workspace.Optimize().Poses().string()));
  }
  if (!options.gt.empty() && fs::exists(products.Dem()) && fs::exists(GroundTruthFiles{options.gt}.Dem())) {
    result["dem"] = DemMetrics(products.Dem(), GroundTruthFiles{options.gt}.Dem(), workspace);
    if (fs::exists(products.Mesh()) && fs::exists(products.MeshGeoref())) {
      const nlohmann::json& shift = result["dem"]["horizontal_shift_m"];
      result["mesh"] = MeshMetrics(products.Mesh(), products.MeshGeoref(), products.MeshObj(), GroundTruthFiles{options.gt}.Dem(),
                                   shift[0].get<double>(), shift[1].get<double>());
    }
  }
  return result;
}

}  // namespace seamap
