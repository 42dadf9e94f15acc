#include "seamap/camera/triangulation.h"

#include <memory>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <ceres/ceres.h>

#include "seamap/camera/reprojection_cost.h"

namespace seamap {

TriangulatedPoint TriangulateRectified(const PinholeCamera& c, double b, const Eigen::Vector2d& left_px,
                                       double right_u_px, double sigma_px) {
  TriangulatedPoint out;
  const double d = left_px.x() - right_u_px;
  if (!(d > 0.0) || !(b > 0.0)) return out;
  const double du = left_px.x() - c.cx, dv = left_px.y() - c.cy;
  const double z = c.fx * b / d;
  out.point = {du * b / d, dv * c.fx * b / (c.fy * d), z};
  // Jacobian of (X, Y, Z) with respect to (u_left, v, u_right).
  Eigen::Matrix3d J;
  const double d2 = d * d;
  J << b / d - du * b / d2, 0.0, du * b / d2,                          //
      -dv * c.fx * b / (c.fy * d2), c.fx * b / (c.fy * d), dv * c.fx * b / (c.fy * d2),  //
      -c.fx * b / d2, 0.0, c.fx * b / d2;
  out.covariance = sigma_px * sigma_px * J * J.transpose();
  out.valid = true;
  return out;
}

namespace {
// Linear triangulation in normalised coordinates; w <= 0 means no valid point.
bool Dlt(const Eigen::Vector2d& n1, const Eigen::Vector2d& n2, const Rigid3& right_from_left, Eigen::Vector3d* point) {
  Eigen::Matrix<double, 3, 4> P1 = Eigen::Matrix<double, 3, 4>::Zero();
  P1.leftCols<3>().setIdentity();
  Eigen::Matrix<double, 3, 4> P2;
  P2.leftCols<3>() = right_from_left.RotationMatrix();
  P2.col(3) = right_from_left.translation;
  Eigen::Matrix4d A;
  A.row(0) = n1.x() * P1.row(2) - P1.row(0);
  A.row(1) = n1.y() * P1.row(2) - P1.row(1);
  A.row(2) = n2.x() * P2.row(2) - P2.row(0);
  A.row(3) = n2.y() * P2.row(2) - P2.row(1);
  const Eigen::Vector4d h = Eigen::JacobiSVD<Eigen::Matrix4d>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h(3)) < 1e-15) return false;
  *point = h.head<3>() / h(3);
  return point->z() > 0.0 && (right_from_left * *point).z() > 0.0;
}
}  // namespace

TriangulatedPoint TriangulateTwoView(const PinholeCamera& left, const PinholeCamera& right,
                                     const Rigid3& right_from_left, const Eigen::Vector2d& left_px,
                                     const Eigen::Vector2d& right_px, double sigma_px) {
  TriangulatedPoint out;
  Eigen::Vector3d x;
  if (!Dlt(left.Undistort(left_px), right.Undistort(right_px), right_from_left, &x)) return out;
  std::unique_ptr<ceres::CostFunction> costs[2] = {
      std::unique_ptr<ceres::CostFunction>(ReprojectionCost::Create(left, Rigid3::Identity(), left_px)),
      std::unique_ptr<ceres::CostFunction>(ReprojectionCost::Create(right, right_from_left, right_px))};
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (auto& c : costs) problem.AddResidualBlock(c.get(), nullptr, x.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 20;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return out;
  // Information J^T J of the two reprojections at the optimum.
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  for (auto& c : costs) {
    double residual[2];
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> J;
    double* jacobians[1] = {J.data()};
    const double* parameters[1] = {x.data()};
    if (!c->Evaluate(parameters, residual, jacobians)) return out;  // behind the camera
    information += J.transpose() * J;
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(information);
  if (!lu.isInvertible()) return out;
  out.point = x;
  out.covariance = sigma_px * sigma_px * lu.inverse();
  out.valid = true;
  return out;
}

}  // namespace seamap
