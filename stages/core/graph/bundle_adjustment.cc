#include "seamap/graph/bundle_adjustment.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <fmt/format.h>

#include "seamap/core/fs.h"
#include "seamap/core/error.h"
#include "seamap/core/timer.h"

namespace seamap {

const OptionTable& BundleAdjustmentOptions::Table() {
  static const OptionTable table = OptionTable("bundle_adjust_bal", "bundle adjustment of a BAL problem", {
      {"solver", &BundleAdjustmentOptions::solver, "",
       Choices{"auto", "sparse_schur", "dense_schur", "iterative_schur"}, "auto",
       "auto (dense_schur up to 200 cameras: the reduced camera system is small and dense; sparse_schur above), "
       "sparse_schur, dense_schur or iterative_schur (conjugate gradients, Schur-Jacobi preconditioner)"},
      {"loss", &BundleAdjustmentOptions::loss, "", Choices{"none", "huber", "cauchy"}, "none",
       "robust loss on the reprojection error"},
      // The key is not loss_scale_px so that the flag stays --loss-scale.
      {"loss_scale", &BundleAdjustmentOptions::loss_scale_px, "px", Range::Above(0), 1.0, "robust loss scale"},
      {"max_iterations", &BundleAdjustmentOptions::max_iterations, "", Range::AtLeast(0), 100,
       "Levenberg-Marquardt iterations at most"},
      {"function_tolerance", &BundleAdjustmentOptions::function_tolerance, "", Range::Above(0), 1e-6,
       "stop when an iteration lowers the cost by less than this fraction"},
      {"threads", &BundleAdjustmentOptions::threads, "", Range::AtLeast(1), 1, "threads for Ceres"},
  });
  return table;
}

BundleAdjustmentOptions::BundleAdjustmentOptions() { Table().SetDefaults(this); }
bool BundleAdjustmentOptions::Check(std::string* why) const { return Table().Check(*this, why); }

BalProblem ReadBal(const std::string& path) {
  std::ifstream in = OpenInput(path);
  long line = 0;
  std::string text;
  // The next line that is not blank (BAL is whitespace-separated: some
  // published files have a blank line after the header).
  auto next_line = [&](const char* what) -> std::istringstream {
    do {
      if (!std::getline(in, text)) {
        throw InputError(path, line + 1, fmt::format("unexpected end of file: expected {}", what));
      }
      ++line;
    } while (text.find_first_not_of(" \t\r") == std::string::npos);
    return std::istringstream(text);
  };
  BalProblem p;
  long cameras = 0, points = 0, observations = 0;
  {
    std::istringstream s = next_line("the header (cameras points observations)");
    if (!(s >> cameras >> points >> observations) || cameras <= 0 || points <= 0 || observations <= 0) {
      throw InputError(path, line, "expected the header: cameras points observations (positive counts)");
    }
  }
  p.observations.resize(static_cast<size_t>(observations));
  for (auto& o : p.observations) {
    std::istringstream s = next_line("an observation");
    if (!(s >> o.camera >> o.point >> o.pixel.x() >> o.pixel.y())) {
      throw InputError(path, line, "expected an observation: camera point x y");
    }
    if (o.camera < 0 || o.camera >= cameras || o.point < 0 || o.point >= points) {
      throw InputError(path, line, fmt::format("camera {} or point {} out of range ({} cameras, {} points)", o.camera,
                                               o.point, cameras, points));
    }
  }
  auto number = [&](const char* what) {
    std::istringstream s = next_line(what);
    double v = 0;
    if (!(s >> v) || !std::isfinite(v)) throw InputError(path, line, fmt::format("expected {} (a finite number)", what));
    return v;
  };
  p.cameras.resize(static_cast<size_t>(cameras));
  for (auto& c : p.cameras)
    for (int k = 0; k < 9; ++k) c[k] = number("a camera parameter");
  p.points.resize(static_cast<size_t>(points));
  for (auto& x : p.points)
    for (int k = 0; k < 3; ++k) x[k] = number("a point coordinate");
  return p;
}

namespace {

// BAL's camera model and reprojection residual (px).
struct BalReprojection {
  Eigen::Vector2d observed;
  template <typename T>
  bool operator()(const T* camera, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(camera, point, p);
    p[0] += camera[3];
    p[1] += camera[4];
    p[2] += camera[5];
    const T xp = -p[0] / p[2], yp = -p[1] / p[2];
    const T r2 = xp * xp + yp * yp;
    const T distortion = T(1.0) + r2 * (camera[7] + camera[8] * r2);
    residual[0] = camera[6] * distortion * xp - T(observed.x());
    residual[1] = camera[6] * distortion * yp - T(observed.y());
    return true;
  }
};

}  // namespace

BundleAdjustmentSummary AdjustBundle(const BundleAdjustmentOptions& options, BalProblem* bal) {
  CheckOptionsOrThrow(options);
  BundleAdjustmentSummary summary;
  ceres::Problem problem;
  for (const BalProblem::Observation& o : bal->observations) {
    ceres::LossFunction* loss = nullptr;
    if (options.loss == "huber") loss = new ceres::HuberLoss(options.loss_scale_px);
    if (options.loss == "cauchy") loss = new ceres::CauchyLoss(options.loss_scale_px);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BalReprojection, 2, 9, 3>(new BalReprojection{o.pixel}),
                             loss, bal->cameras[static_cast<size_t>(o.camera)].data(),
                             bal->points[static_cast<size_t>(o.point)].data());
  }
  ceres::Solver::Options s;
  summary.solver = options.solver;
  if (summary.solver == "auto") summary.solver = bal->cameras.size() <= 200 ? "dense_schur" : "sparse_schur";
  if (summary.solver == "dense_schur") {
    s.linear_solver_type = ceres::DENSE_SCHUR;
  } else if (summary.solver == "sparse_schur") {
    s.linear_solver_type = ceres::SPARSE_SCHUR;
    s.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else {
    s.linear_solver_type = ceres::ITERATIVE_SCHUR;
    s.preconditioner_type = ceres::SCHUR_JACOBI;
  }
  // The points first (eliminated), then the cameras.
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (Eigen::Vector3d& x : bal->points) {
    if (problem.HasParameterBlock(x.data())) ordering->AddElementToGroup(x.data(), 0);
  }
  for (auto& c : bal->cameras) {
    if (problem.HasParameterBlock(c.data())) ordering->AddElementToGroup(c.data(), 1);
  }
  s.linear_solver_ordering.reset(ordering);
  s.max_num_iterations = options.max_iterations;
  s.function_tolerance = options.function_tolerance;
  s.num_threads = options.threads;
  s.logging_type = ceres::SILENT;
  ceres::Solver::Summary result;
  Timer t;
  ceres::Solve(s, &problem, &result);
  summary.solve_s = t.ElapsedSeconds();
  summary.initial_cost = result.initial_cost;
  summary.final_cost = result.final_cost;
  summary.iterations = static_cast<int>(result.iterations.size()) - 1;
  summary.termination = result.message;
  return summary;
}

}  // namespace seamap
