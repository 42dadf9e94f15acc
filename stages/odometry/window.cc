#include "window.h"

#include <algorithm>

#include <ceres/ceres.h>

#include "seamap/camera/stereo_costs.h"

namespace seamap::odometry {

Rigid3 SlidingWindow::Pose7::AsRigid() const {
  return Rigid3(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
}

SlidingWindow::SlidingWindow(const RectifiedCamera& camera, const WindowOptions& options)
    : camera_(camera), options_(options) {}

void SlidingWindow::Reset() {
  poses_.clear();
  segments_.clear();
}

void SlidingWindow::Add(int frame, const Rigid3& world_from_camera, const std::vector<WindowObservation>& observations) {
  Pose7 p;
  p.frame = frame;
  const Eigen::Quaterniond& q = world_from_camera.rotation;
  p.q[0] = q.w();
  p.q[1] = q.x();
  p.q[2] = q.y();
  p.q[3] = q.z();
  for (int k = 0; k < 3; ++k) p.t[k] = world_from_camera.translation[k];
  poses_.push_back(p);
  for (const WindowObservation& o : observations) segments_[o.segment].observations.emplace_back(o.frame, o.pixels);
  if (static_cast<int>(poses_.size()) <= options_.size) return;
  // The oldest pair leaves, with its observations.
  const int gone = poses_.front().frame;
  poses_.pop_front();
  for (auto it = segments_.begin(); it != segments_.end();) {
    auto& obs = it->second.observations;
    obs.erase(std::remove_if(obs.begin(), obs.end(), [&](const auto& o) { return o.first == gone; }), obs.end());
    it = obs.empty() ? segments_.erase(it) : std::next(it);
  }
}

std::vector<int> SlidingWindow::Frames() const {
  std::vector<int> out;
  for (const Pose7& p : poses_) out.push_back(p.frame);
  return out;
}

Rigid3 SlidingWindow::Pose(int frame) const {
  for (const Pose7& p : poses_) {
    if (p.frame == frame) return p.AsRigid();
  }
  return Rigid3::Identity();
}

bool SlidingWindow::Optimize(double* offset_px, double* offset_variance) {
  if (poses_.size() < 2) return false;
  // The poses (q, t each), the offset and the points as parameters in one
  // array, in the window's order: Ceres orders a group's blocks (and its
  // covariance the columns) by address, and separate allocations' or map
  // nodes' addresses differ from run to run (so would the rounding, and then
  // the results). The points are appended once chosen.
  std::vector<double> f(7 * poses_.size() + 1);
  for (size_t k = 0; k < poses_.size(); ++k) {
    std::copy(poses_[k].q, poses_[k].q + 4, &f[7 * k]);
    std::copy(poses_[k].t, poses_[k].t + 3, &f[7 * k + 4]);
  }
  f.back() = *offset_px;
  // The points: segments seen in two pairs or more, the longest first, but
  // every pair keeps its share (a pair seen only by short tracks, as in a
  // turn, must not be left unconstrained by longer tracks elsewhere).
  std::vector<std::pair<size_t, int64_t>> candidates;
  for (const auto& [id, s] : segments_) {
    if (s.observations.size() >= 2) candidates.emplace_back(s.observations.size(), id);
  }
  if (candidates.empty()) return false;
  std::stable_sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  const int share = std::max(1, options_.max_points / static_cast<int>(poses_.size()));
  std::map<int, int> per_frame;
  std::vector<int64_t> order;
  std::vector<bool> taken(candidates.size(), false);
  for (size_t k = 0; k < candidates.size(); ++k) {
    const Segment& s = segments_[candidates[k].second];
    const bool needed = std::any_of(s.observations.begin(), s.observations.end(),
                                    [&](const auto& o) { return per_frame[o.first] < share; });
    if (!needed) continue;
    taken[k] = true;
    order.push_back(candidates[k].second);
    for (const auto& o : s.observations) ++per_frame[o.first];
  }
  for (size_t k = 0; k < candidates.size() && static_cast<int>(order.size()) < options_.max_points; ++k) {
    if (!taken[k]) order.push_back(candidates[k].second);
  }

  const size_t first_point = f.size();
  f.resize(first_point + 3 * order.size());
  std::map<int, double*> pose_of;  // frame -> its q (t follows at +4)
  for (size_t k = 0; k < poses_.size(); ++k) pose_of[poses_[k].frame] = &f[7 * k];
  double& offset = f[first_point - 1];

  const RectifiedStereo stereo = RectifiedStereo::Of(camera_, options_.sigma_px);
  ceres::Problem problem(MotionProblem::OwningManifolds());
  for (size_t k = 0; k < poses_.size(); ++k) {
    problem.AddParameterBlock(&f[7 * k], 4, new LeftRotationManifold);
    problem.AddParameterBlock(&f[7 * k + 4], 3);
  }
  problem.SetParameterBlockConstant(&f[0]);
  problem.SetParameterBlockConstant(&f[4]);
  problem.AddParameterBlock(&offset, 1);
  struct Block {
    int64_t segment;
    int frame;
    ceres::ResidualBlockId id;
  };
  std::vector<Block> blocks;
  std::vector<double*> points;
  std::vector<int64_t> point_segment;
  for (int64_t id : order) {
    Segment& s = segments_[id];
    if (!s.has_world) {
      // Triangulated in its first pair of the window.
      const auto& [frame, px] = s.observations.front();
      const double d = px.x() - px.z() + offset;
      if (d <= 1e-3) continue;
      const double z = camera_.fx * camera_.baseline_m / d;
      const Eigen::Vector3d p((px.x() - camera_.cx) * z / camera_.fx, (px.y() - camera_.cy) * z / camera_.fy, z);
      const double* q = pose_of[frame];
      s.world = Rigid3(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(q[4], q[5], q[6])) * p;
      s.has_world = true;
    }
    points.push_back(&f[first_point + 3 * points.size()]);
    Eigen::Map<Eigen::Vector3d>(points.back()) = s.world;
    point_segment.push_back(id);
    for (const auto& [frame, px] : s.observations) {
      double* q = pose_of[frame];
      blocks.push_back({id, frame,
                        problem.AddResidualBlock(StereoToCost::Create(stereo, px), MakeLoss(options_.loss, options_.loss_scale),
                                                 q, q + 4, points.back(), &offset)});
    }
  }
  if (options_.estimate_offset) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<OffsetPrior, 1, 1>(new OffsetPrior{*offset_px, options_.offset_sigma_px}),
        nullptr, &offset);
  } else {
    problem.SetParameterBlockConstant(&offset);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (double* x : points) ordering->AddElementToGroup(x, 0);
  for (size_t k = 0; k < poses_.size(); ++k) {
    ordering->AddElementToGroup(&f[7 * k], 1);
    ordering->AddElementToGroup(&f[7 * k + 4], 1);
  }
  ordering->AddElementToGroup(&offset, 1);
  solver.linear_solver_ordering.reset(ordering);
  solver.max_num_iterations = options_.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) return false;
  for (size_t k = 0; k < points.size(); ++k) segments_[point_segment[k]].world = Eigen::Map<const Eigen::Vector3d>(points[k]);
  for (size_t k = 0; k < poses_.size(); ++k) {
    std::copy(&f[7 * k], &f[7 * k + 4], poses_[k].q);
    std::copy(&f[7 * k + 4], &f[7 * k + 7], poses_[k].t);
  }
  *offset_px = offset;
  if (offset_variance != nullptr) {
    // The offset's variance with the poses and points marginalised.
    *offset_variance = 0.0;
    ceres::Covariance::Options covariance_options;
    ceres::Covariance covariance(covariance_options);
    double v = 0;
    const std::vector<std::pair<const double*, const double*>> block = {{&offset, &offset}};
    if (options_.estimate_offset && covariance.Compute(block, &problem) &&
        covariance.GetCovarianceBlock(&offset, &offset, &v)) {
      *offset_variance = v;
    }
  }
  // Observations far from the adjusted geometry leave the window for good.
  for (const Block& b : blocks) {
    double cost = 0;
    double r[3];
    if (problem.EvaluateResidualBlock(b.id, false, &cost, r, nullptr) && 2 * cost <= options_.outlier_chi2) continue;
    auto& obs = segments_[b.segment].observations;
    obs.erase(std::remove_if(obs.begin(), obs.end(), [&](const auto& o) { return o.first == b.frame; }), obs.end());
  }
  return true;
}

}  // namespace seamap::odometry
