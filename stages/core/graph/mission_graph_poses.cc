#include "graph/mission_graph_poses.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "seamap/geometry/rotation.h"

namespace seamap {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

void StorePose(const Rigid3& pose, double* p) {
  p[0] = pose.rotation.x();
  p[1] = pose.rotation.y();
  p[2] = pose.rotation.z();
  p[3] = pose.rotation.w();
  for (int k = 0; k < 3; ++k) p[4 + k] = pose.translation[k];
}

// The relative camera pose as a function of the two vehicle poses'
// left perturbations, for numeric Jacobians.
Rigid3 Perturbed(const Rigid3& pose, const Eigen::Matrix<double, 6, 1>& delta) {
  return Rigid3(Eigen::Quaterniond(RotationFromVector(delta.head<3>()) * pose.RotationMatrix()),
                pose.translation + delta.tail<3>());
}

Eigen::Matrix<double, 6, 1> RelativeError(const Rigid3& a, const Rigid3& b) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = RotationVector(Eigen::Matrix3d(a.RotationMatrix() * b.RotationMatrix().transpose()));
  e.tail<3>() = a.translation - b.translation;
  return e;
}

}  // namespace

void RelativeCameraPose(const Rigid3& vi, const Rigid3& vj, const Rigid3& mi, const Rigid3& mj, const Matrix6d& cii,
                        const Matrix6d& cjj, const Matrix6d& cij, Rigid3* to_in_from, Matrix6d* covariance) {
  auto relative = [&](const Rigid3& a, const Rigid3& b) { return (a * mi).Inverse() * (b * mj); };
  *to_in_from = relative(vi, vj);
  Eigen::Matrix<double, 6, 12> j;
  const double h = 1e-6;
  for (int k = 0; k < 12; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[k % 6] = h;
    const Rigid3 plus = k < 6 ? relative(Perturbed(vi, d), vj) : relative(vi, Perturbed(vj, d));
    const Rigid3 minus = k < 6 ? relative(Perturbed(vi, -d), vj) : relative(vi, Perturbed(vj, -d));
    j.col(k) = (RelativeError(plus, *to_in_from) - RelativeError(minus, *to_in_from)) / (2 * h);
  }
  Eigen::Matrix<double, 12, 12> joint;
  joint << cii, cij, cij.transpose(), cjj;
  *covariance = j * joint * j.transpose();
}

namespace mission {

size_t FirstPoint(int n) { return 7 * static_cast<size_t>(n) + 8; }

const double* PoseIn(const std::vector<double>& parameters, int k) { return &parameters[7 * static_cast<size_t>(k)]; }

Rigid3 LoadPose(const double* p) {
  return Rigid3(Eigen::Quaterniond(p[3], p[0], p[1], p[2]), Eigen::Vector3d(p[4], p[5], p[6]));
}

std::vector<double> StartParameters(const MissionGraphInput& input, const std::vector<Rigid3>& initial, int n,
                                    bool navigation) {
  const size_t first_point = FirstPoint(n);
  std::vector<double> parameters(first_point, 0.0);
  for (int k = 0; k < n; ++k) {
    Rigid3 start;
    if (!initial.empty()) {
      start = initial[k];
    } else if (navigation) {
      start = input.priors[k].WorldFromVehicle();
    } else if (static_cast<int>(input.bridge_world_from_camera.size()) == n) {
      start = input.bridge_world_from_camera[k] * input.vehicle_from_camera[k].Inverse();
    }
    StorePose(start, &parameters[7 * static_cast<size_t>(k)]);
  }
  StorePose(input.rig.right_from_left, &parameters[first_point - 7]);
  return parameters;
}

}  // namespace mission

}  // namespace seamap
