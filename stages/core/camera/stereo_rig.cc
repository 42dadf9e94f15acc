#include "seamap/camera/stereo_rig.h"

#include <cmath>

#include <fmt/format.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {

cv::Mat ReadMatrix(const cv::FileStorage& fs, const std::string& path, const std::string& key, int rows, int cols) {
  const cv::FileNode node = fs[key];
  if (node.empty()) throw InputError(path, 0, "missing key '" + key + "' (expected an opencv-matrix)");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, "key '" + key + "': expected an opencv-matrix (" + e.msg + ")");
  }
  if (m.empty()) throw InputError(path, 0, "key '" + key + "': expected an opencv-matrix, found an empty value");
  m.convertTo(m, CV_64F);
  if (cols < 0) {
    // Distortion: 4, 5 (or more, higher terms must then be zero) coefficients in one row or column.
    m = m.reshape(1, 1);
    if (m.cols < 4) throw InputError(path, 0, "key '" + key + "': expected 4 or 5 distortion coefficients");
    for (int i = 5; i < m.cols; ++i) {
      if (m.at<double>(0, i) != 0.0) {
        throw InputError(path, 0, "key '" + key + "': only the k1 k2 p1 p2 k3 model is supported");
      }
    }
  } else if (m.rows * m.cols == rows * cols) {
    m = m.reshape(1, rows);
  } else {
    throw InputError(path, 0,
                     "key '" + key + "': expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                         " matrix, found " + std::to_string(m.rows) + "x" + std::to_string(m.cols));
  }
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      if (!std::isfinite(m.at<double>(r, c))) throw InputError(path, 0, "key '" + key + "': non-finite value");
    }
  }
  return m;
}

int ReadInt(const cv::FileStorage& fs, const std::string& path, const std::string& key) {
  const cv::FileNode node = fs[key];
  if (node.empty() || !(node.isInt() || node.isReal())) {
    throw InputError(path, 0, "missing or non-numeric key '" + key + "' (expected a positive integer)");
  }
  const double d = static_cast<double>(node);
  if (!(d > 0) || d != std::floor(d) || d > 1e6) {
    throw InputError(path, 0, fmt::format("key '{}': expected a positive integer number of pixels, found {}", key, d));
  }
  return static_cast<int>(d);
}

PinholeCamera MakeCamera(const cv::Mat& K, const cv::Mat& D, int width, int height, const std::string& path,
                         const std::string& key) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  if (!(c.fx > 0 && c.fy > 0)) throw InputError(path, 0, "key '" + key + "': focal lengths must be positive");
  if (K.at<double>(2, 2) != 1.0 || K.at<double>(1, 0) != 0.0 || K.at<double>(2, 0) != 0.0 ||
      K.at<double>(2, 1) != 0.0) {
    throw InputError(path, 0, "key '" + key + "': expected a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  if (K.at<double>(0, 1) != 0.0) throw InputError(path, 0, "key '" + key + "': a non-zero skew is not supported");
  // Plausible for a pinhole camera: a field of view of 3 to 157 degrees
  // across the width, near-square pixels, the principal point in the image.
  if (c.fx < 0.1 * width || c.fx > 20.0 * width) {
    throw InputError(path, 0,
                     fmt::format("key '{}': fx {} px for an image {} px wide (a field of view of {:.1f} deg): "
                                 "expected 0.1 to 20 times the width (157 to 3 deg)",
                                 key, c.fx, width, 2 * std::atan(width / (2 * c.fx)) * 180 / M_PI));
  }
  if (c.fy < 0.5 * c.fx || c.fy > 2.0 * c.fx) {
    throw InputError(path, 0,
                     fmt::format("key '{}': fx {} and fy {} px differ by more than a factor of 2", key, c.fx, c.fy));
  }
  if (c.cx < 0 || c.cx > width || c.cy < 0 || c.cy > height) {
    throw InputError(
        path, 0,
        fmt::format("key '{}': principal point ({}, {}) outside the {}x{} image", key, c.cx, c.cy, width, height));
  }
  for (int i = 0; i < std::min(5, D.cols); ++i) c.distortion[i] = D.at<double>(0, i);
  return c;
}

// Opens `path` (a regular file: OpenCV would block on a FIFO) for reading into *fs.
void OpenFileStorage(const std::string& path, cv::FileStorage* fs) {
  OpenInput(path);
  try {
    if (!fs->open(path, cv::FileStorage::READ)) throw IoError(path, "cannot open as OpenCV FileStorage");
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, "not a readable OpenCV FileStorage file: " + e.msg);
  }
}

}  // namespace

StereoRig ReadStereoRigYaml(const std::string& path) {
  if (!fs::exists(path)) throw IoError(path, "calibration file does not exist");
  cv::FileStorage fs;
  OpenFileStorage(path, &fs);
  return ReadStereoRigKeys(fs, path);
}

StereoRig ReadStereoRigKeys(const cv::FileStorage& fs, const std::string& path) {
  const int width = ReadInt(fs, path, "image_width");
  const int height = ReadInt(fs, path, "image_height");
  int width_r = width, height_r = height;
  if (!fs["image_width_right"].empty()) width_r = ReadInt(fs, path, "image_width_right");
  if (!fs["image_height_right"].empty()) height_r = ReadInt(fs, path, "image_height_right");
  StereoRig rig;
  rig.left = MakeCamera(ReadMatrix(fs, path, "K1", 3, 3), ReadMatrix(fs, path, "D1", 1, -1), width, height, path, "K1");
  rig.right =
      MakeCamera(ReadMatrix(fs, path, "K2", 3, 3), ReadMatrix(fs, path, "D2", 1, -1), width_r, height_r, path, "K2");
  const cv::Mat R = ReadMatrix(fs, path, "R", 3, 3);
  const cv::Mat T = ReadMatrix(fs, path, "T", 3, 1);
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(R, r);
  cv::cv2eigen(T, t);
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-6 || r.determinant() < 0) {
    throw InputError(path, 0, "key 'R': expected a rotation matrix (orthonormal, det +1)");
  }
  constexpr double kMinBaselineM = 0.005, kMaxBaselineM = 10.0;
  if (!(t.norm() >= kMinBaselineM && t.norm() <= kMaxBaselineM)) {
    throw InputError(path, 0,
                     fmt::format("key 'T': a baseline of {} m, expected {} to {} m (T is in metres: "
                                 "millimetres given?)",
                                 t.norm(), kMinBaselineM, kMaxBaselineM));
  }
  rig.right_from_left = Rigid3(r, t);
  return rig;
}

void WriteStereoRigYaml(const StereoRig& rig, const std::string& path) {
  AtomicFile out(path);
  {
    cv::FileStorage fs(out.temp_path().string(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throw IoError(path, "cannot open for writing");
    WriteStereoRigKeys(rig, &fs);
  }
  out.Commit();
}

void WriteStereoRigKeys(const StereoRig& rig, cv::FileStorage* storage) {
  cv::FileStorage& fs = *storage;
  {
    fs << "image_width" << rig.left.width << "image_height" << rig.left.height;
    if (rig.right.width != rig.left.width || rig.right.height != rig.left.height) {
      fs << "image_width_right" << rig.right.width << "image_height_right" << rig.right.height;
    }
    cv::Mat R, T;
    cv::eigen2cv(rig.right_from_left.RotationMatrix(), R);
    cv::eigen2cv(rig.right_from_left.translation, T);
    fs << "K1" << CameraMatrixCv(rig.left) << "D1" << DistortionCv(rig.left) << "K2" << CameraMatrixCv(rig.right)
       << "D2" << DistortionCv(rig.right);
    fs << "R" << R << "T" << T;
  }
}

std::vector<RingCamera> ReadCameraRingYaml(const std::string& path) {
  cv::FileStorage fs;
  OpenFileStorage(path, &fs);
  const cv::FileNode n = fs["camera_count"];
  if (n.empty() || !n.isInt() || static_cast<int>(n) < 0) {
    throw InputError(path, 0, "missing or bad key 'camera_count' (expected an integer >= 0)");
  }
  const int count = static_cast<int>(n);
  std::vector<RingCamera> ring;
  for (int i = 0; i < count; ++i) {
    const std::string key = "camera_" + std::to_string(i) + "_";
    RingCamera c;
    c.camera = MakeCamera(ReadMatrix(fs, path, key + "K", 3, 3), ReadMatrix(fs, path, key + "D", 1, -1),
                          ReadInt(fs, path, key + "width"), ReadInt(fs, path, key + "height"), path, key + "K");
    const cv::Mat m = ReadMatrix(fs, path, key + "rig_T_camera", 4, 4);
    Eigen::Matrix4d t;
    cv::cv2eigen(m, t);
    const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
    if (t.row(3) != Eigen::RowVector4d(0, 0, 0, 1) || (r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        r.determinant() < 0) {
      throw InputError(path, 0,
                       "key '" + key +
                           "rig_T_camera': expected a rigid transform (orthonormal rotation, "
                           "last row 0 0 0 1)");
    }
    c.rig_from_camera = Rigid3(r, Eigen::Vector3d(t.topRightCorner<3, 1>()));
    ring.push_back(c);
  }
  return ring;
}

void WriteCameraRingYaml(const std::vector<RingCamera>& ring, const std::string& path) {
  AtomicFile out(path);
  {
    cv::FileStorage fs(out.temp_path().string(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throw IoError(path, "cannot open for writing");
    fs << "camera_count" << static_cast<int>(ring.size());
    for (size_t i = 0; i < ring.size(); ++i) {
      const std::string key = "camera_" + std::to_string(i) + "_";
      cv::Mat m;
      cv::eigen2cv(ring[i].rig_from_camera.Matrix(), m);
      fs << key + "width" << ring[i].camera.width << key + "height" << ring[i].camera.height;
      fs << key + "K" << CameraMatrixCv(ring[i].camera) << key + "D" << DistortionCv(ring[i].camera);
      fs << key + "rig_T_camera" << m;
    }
  }
  out.Commit();
}

StereoRectification ComputeRectification(const StereoRig& rig, double alpha) {
  StereoRectification r;
  cv::Mat R, T;
  cv::eigen2cv(rig.right_from_left.RotationMatrix(), R);
  cv::eigen2cv(rig.right_from_left.translation, T);
  if (rig.left.width != rig.right.width || rig.left.height != rig.right.height) {
    throw Error("stereo rectification needs both cameras at the same image size (left " +
                std::to_string(rig.left.width) + "x" + std::to_string(rig.left.height) + ", right " +
                std::to_string(rig.right.width) + "x" + std::to_string(rig.right.height) + ")");
  }
  const cv::Size size(rig.left.width, rig.left.height);
  cv::stereoRectify(CameraMatrixCv(rig.left), DistortionCv(rig.left), CameraMatrixCv(rig.right),
                    DistortionCv(rig.right), size, R, T, r.R1, r.R2, r.P1, r.P2, r.Q, cv::CALIB_ZERO_DISPARITY, alpha,
                    size);
  r.rectified.width = size.width;
  r.rectified.height = size.height;
  r.rectified.fx = r.P1.at<double>(0, 0);
  r.rectified.fy = r.P1.at<double>(1, 1);
  r.rectified.cx = r.P1.at<double>(0, 2);
  r.rectified.cy = r.P1.at<double>(1, 2);
  // P2 = [f 0 cx -f*b; ...] for a horizontal rig (b = baseline along x).
  const double tx = r.P2.at<double>(0, 3) / r.P2.at<double>(0, 0);
  const double ty = r.P2.at<double>(1, 3) / r.P2.at<double>(1, 1);
  r.baseline_m = std::hypot(tx, ty);
  Eigen::Matrix3d r1;
  cv::cv2eigen(r.R1, r1);
  r.rect_left_from_left = Rigid3(r1, Eigen::Vector3d::Zero());
  return r;
}

Eigen::Vector2d RawLeftPixel(const StereoRig& rig, const StereoRectification& rect, const Eigen::Vector2d& p) {
  const PinholeCamera& c = rect.rectified;
  const Eigen::Vector3d ray_rect((p.x() - c.cx) / c.fx, (p.y() - c.cy) / c.fy, 1.0);
  return rig.left.Project(rect.rect_left_from_left.rotation.inverse() * ray_rect);
}

Eigen::Vector2d RawRightPixel(const StereoRig& rig, const StereoRectification& rect, const Eigen::Vector2d& p) {
  const PinholeCamera& c = rect.rectified;
  const Eigen::Vector3d ray_rect((p.x() - c.cx) / c.fx, (p.y() - c.cy) / c.fy, 1.0);
  Eigen::Matrix3d r2;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r2(i, j) = rect.R2.at<double>(i, j);
  return rig.right.Project(r2.transpose() * ray_rect);
}

RectificationMaps ComputeRectificationMaps(const StereoRig& rig, const StereoRectification& rect) {
  const cv::Size size(rect.rectified.width, rect.rectified.height);
  RectificationMaps m;
  cv::initUndistortRectifyMap(CameraMatrixCv(rig.left), DistortionCv(rig.left), rect.R1, rect.P1, size, CV_32FC1,
                              m.left_x, m.left_y);
  cv::initUndistortRectifyMap(CameraMatrixCv(rig.right), DistortionCv(rig.right), rect.R2, rect.P2, size, CV_32FC1,
                              m.right_x, m.right_y);
  return m;
}

void RectifyPair(const RectificationMaps& maps, const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rectified,
                 cv::Mat* right_rectified) {
  cv::remap(left, *left_rectified, maps.left_x, maps.left_y, cv::INTER_LINEAR);
  cv::remap(right, *right_rectified, maps.right_x, maps.right_y, cv::INTER_LINEAR);
}

}  // namespace seamap
