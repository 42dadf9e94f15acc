#include "seamap/formats/rig.h"

#include <opencv2/core/eigen.hpp>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {

void WriteRigFile(const RigFile& rig, const std::string& path) {
  AtomicFile out(path);
  {
    cv::FileStorage fs(out.temp_path().string(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throw IoError(path, "cannot open for writing");
    fs << "seamap_format" << "rig" << "format_version" << RigFile::kFormatVersion;
    WriteStereoRigKeys(rig.stereo, &fs);
    cv::Mat R, t;
    cv::eigen2cv(rig.vehicle_from_camera.RotationMatrix(), R);
    cv::eigen2cv(rig.vehicle_from_camera.translation, t);
    fs << "vehicle_R_camera" << R << "vehicle_t_camera" << t;
  }
  out.Commit();
}

RigFile ReadRigFile(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) throw IoError(path, "cannot open for reading");
  } catch (const cv::Exception& e) {
    throw FormatError(path, "not a readable OpenCV FileStorage file: " + e.msg);
  }
  if (static_cast<std::string>(fs["seamap_format"]) != "rig") throw FormatError(path, "not a seamap rig file");
  if (static_cast<int>(fs["format_version"]) != RigFile::kFormatVersion) {
    throw FormatError(path, "format_version " + std::to_string(static_cast<int>(fs["format_version"])) +
                                ", this seamap reads " + std::to_string(RigFile::kFormatVersion));
  }
  RigFile rig;
  rig.stereo = ReadStereoRigKeys(fs, path);
  cv::Mat R, t;
  fs["vehicle_R_camera"] >> R;
  fs["vehicle_t_camera"] >> t;
  if (R.rows != 3 || R.cols != 3 || t.total() != 3) throw FormatError(path, "missing vehicle_R_camera/vehicle_t_camera");
  Eigen::Matrix3d r;
  Eigen::Vector3d tv;
  cv::cv2eigen(R, r);
  cv::cv2eigen(t.reshape(1, 3), tv);
  rig.vehicle_from_camera = Rigid3(r, tv);
  return rig;
}

}  // namespace seamap
