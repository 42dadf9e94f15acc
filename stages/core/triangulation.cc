#include "seamap/camera/triangulation.h"

#include <Eigen/SVD>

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
  auto solve = [&](const Eigen::Vector4d& px, Eigen::Vector3d* p) {
    return Dlt(left.Undistort(px.head<2>()), right.Undistort(px.tail<2>()), right_from_left, p);
  };
  Eigen::Vector4d px;
  px << left_px, right_px;
  if (!solve(px, &out.point)) return out;
  // Covariance: central differences of the solution in the four pixel coordinates.
  Eigen::Matrix<double, 3, 4> J;
  const double h = 1e-3;
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector4d plus = px, minus = px;
    plus(i) += h;
    minus(i) -= h;
    Eigen::Vector3d p_plus, p_minus;
    if (!solve(plus, &p_plus) || !solve(minus, &p_minus)) return out;
    J.col(i) = (p_plus - p_minus) / (2.0 * h);
  }
  out.covariance = sigma_px * sigma_px * J * J.transpose();
  out.valid = true;
  return out;
}

}  // namespace seamap
