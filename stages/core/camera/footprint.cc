#include "seamap/camera/footprint.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

namespace seamap {

std::vector<Eigen::Vector2d> Footprint(const Rigid3& world_from_camera, const Eigen::Matrix3d& k, int width, int height,
                                       double floor_z) {
  const Eigen::Matrix3d k_inverse = k.inverse();
  const Eigen::Vector3d c = world_from_camera.translation;
  std::vector<Eigen::Vector2d> polygon;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(width - 0.5, -0.5),
                                       Eigen::Vector2d(width - 0.5, height - 0.5), Eigen::Vector2d(-0.5, height - 0.5)}) {
    const Eigen::Vector3d ray = world_from_camera.rotation * (k_inverse * corner.homogeneous());
    const double s = (floor_z - c.z()) / ray.z();
    if (!(ray.z() > 1e-9) || !(s > 0)) return {};
    polygon.push_back((c + s * ray).head<2>());
  }
  return polygon;
}

namespace {

std::vector<cv::Point2f> ToCv(const std::vector<Eigen::Vector2d>& p, const Eigen::Vector2d& origin) {
  std::vector<cv::Point2f> out;
  for (const Eigen::Vector2d& q : p) out.emplace_back(static_cast<float>(q.x() - origin.x()), static_cast<float>(q.y() - origin.y()));
  return out;
}

}  // namespace

double FootprintOverlap(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  if (a.size() < 3 || b.size() < 3) return 0.0;
  const Eigen::Vector2d origin = a.front();  // float precision near the polygons
  const std::vector<cv::Point2f> pa = ToCv(a, origin), pb = ToCv(b, origin);
  const double area_a = std::abs(cv::contourArea(pa)), area_b = std::abs(cv::contourArea(pb));
  if (area_a <= 0 || area_b <= 0) return 0.0;
  std::vector<cv::Point2f> inter;
  const double common = cv::intersectConvexConvex(pa, pb, inter, true);
  return std::max(0.0, common) / std::min(area_a, area_b);
}

}  // namespace seamap
