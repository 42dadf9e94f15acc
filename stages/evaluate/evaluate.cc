#include "seamap/evaluate/evaluate.h"

#include <cmath>
#include <map>

#include <Eigen/Geometry>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/formats/trajectory.h"
#include "seamap/formats/workspace.h"

namespace seamap {

bool EvaluateOptions::Check(std::string* why) const {
  if (gt.empty()) return *why = "--gt: the ground-truth folder is required", false;
  if (products.empty()) return *why = "--products: the products folder is required", false;
  if (!(segment_m > 0)) return *why = "--segment: expected a positive length in metres", false;
  return true;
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
  nlohmann::json Json() const { return {{"rms_m", n ? std::sqrt(sum2 / n) : 0.0}, {"max_m", max}, {"count", n}}; }
};

nlohmann::json TrajectoryMetrics(const std::vector<TrajectoryRow>& gt, const std::vector<TrajectoryRow>& est,
                                 double segment_m) {
  std::map<std::string, const TrajectoryRow*> by_name;
  for (const TrajectoryRow& r : est) by_name[r.left] = &r;
  std::vector<const TrajectoryRow*> g, e;
  int unmatched = 0;
  for (const TrajectoryRow& r : gt) {
    auto it = by_name.find(r.left);
    if (it == by_name.end() || !it->second->has_camera || !r.has_camera) {
      ++unmatched;
      continue;
    }
    g.push_back(&r);
    e.push_back(it->second);
  }
  nlohmann::json out = {{"pairs", g.size()}, {"pairs_without_estimate", unmatched}};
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

}  // namespace

nlohmann::json RunEvaluate(const EvaluateOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
  const GroundTruthFiles gt{options.gt};
  const ProductFiles products{options.products};
  if (!fs::exists(gt.Trajectory())) throw IoError(gt.Trajectory().string(), "ground-truth trajectory not found");
  if (!fs::exists(products.TrajectoryCsv())) throw IoError(products.TrajectoryCsv().string(), "trajectory product not found");
  nlohmann::json result;
  result["trajectory"] = TrajectoryMetrics(ReadTrajectoryCsv(gt.Trajectory().string()),
                                           ReadTrajectoryCsv(products.TrajectoryCsv().string()), options.segment_m);
  return result;
}

}  // namespace seamap
