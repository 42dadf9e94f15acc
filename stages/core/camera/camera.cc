#include "seamap/camera/camera.h"

#include <opencv2/calib3d.hpp>

#include "seamap/camera/projection.h"

namespace seamap {
namespace {
const cv::TermCriteria kUndistortCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14);
}  // namespace

cv::Mat CameraMatrixCv(const PinholeCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat DistortionCv(const PinholeCamera& c) {
  return cv::Mat(1, 5, CV_64F, const_cast<double*>(c.distortion.data())).clone();
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

bool PinholeCamera::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& n) const {
  Eigen::Vector2d px;
  DistortAndScale(fx, fy, cx, cy, distortion, n.x(), n.y(), &px.x(), &px.y());
  return px;
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  return Distort(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
}

std::vector<Eigen::Vector2d> PinholeCamera::UndistortMany(const std::vector<Eigen::Vector2d>& pixels) const {
  std::vector<Eigen::Vector2d> out(pixels.size());
  if (pixels.empty()) return out;
  if (!HasDistortion()) {
    for (size_t i = 0; i < pixels.size(); ++i) out[i] = {(pixels[i].x() - cx) / fx, (pixels[i].y() - cy) / fy};
    return out;
  }
  std::vector<cv::Point2d> src(pixels.size()), dst;
  for (size_t i = 0; i < pixels.size(); ++i) src[i] = {pixels[i].x(), pixels[i].y()};
  cv::undistortPoints(src, dst, CameraMatrixCv(*this), DistortionCv(*this), cv::noArray(), cv::noArray(), kUndistortCriteria);
  for (size_t i = 0; i < pixels.size(); ++i) out[i] = {dst[i].x, dst[i].y};
  return out;
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& pixel) const { return UndistortMany({pixel})[0]; }

Eigen::Vector3d PinholeCamera::Ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = Undistort(pixel);
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

}  // namespace seamap
