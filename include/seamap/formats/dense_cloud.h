// work/dense/cloud_KKKK.ply: the dense stereo points of one chunk of pairs, a
// binary PLY (PCL) with x, y, z (float32: easting, northing, height up in the
// mission's UTM zone, less the offset of the sidecar cloud_KKKK.json; a
// camera-only survey: the world frame less the offset), red, green, blue,
// sigma and sigma_pose (float32, m: the 1-sigma of the point's height, in
// all, and the part that comes from its pair's pose, shared by the pair's
// points) and pair (int32: the image pair the point came from).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "seamap/core/fs.h"
#include "seamap/formats/workspace.h"

namespace seamap {

struct DenseCloud {
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // added to xyz gives the CRS coordinates
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<float> sigma_m, sigma_pose_m;
  std::vector<int32_t> pair;

  size_t size() const { return xyz.size(); }
  void Append(const DenseCloud& other);  // same offset expected (CHECK)
};

// The cloud's sidecar: {"format", "version", "crs", "epsg", "offset_m", "points",
// "pairs": [{"pair", "points", "density", "gsd_m", "median_range_m"}], ...}.
constexpr int kDenseCloudFormatVersion = 1;

// Writes the PLY (atomically) and its sidecar (`info` gains format, version,
// offset_m and points). Throws IoError.
void WriteDenseCloud(const DenseCloud& cloud, nlohmann::json info, const std::string& ply_path,
                     const std::string& info_path);
// Reads a cloud and, when `info` is given, its sidecar. Throws IoError,
// FormatError (missing properties, wrong format version) naming the file.
DenseCloud ReadDenseCloud(const std::string& ply_path, const std::string& info_path, nlohmann::json* info = nullptr);
// The sidecar alone.
nlohmann::json ReadDenseCloudInfo(const std::string& info_path);

// seamap dense's chunks, as its manifest (work/dense/manifest.json) names
// them: each cloud, its sidecar and the sidecar read. Throws IoError when the
// manifest is missing ("run seamap dense first"), FormatError naming a
// sidecar whose EPSG is not `epsg`.
struct DenseChunks {
  std::vector<fs::path> clouds, cloud_infos;
  std::vector<nlohmann::json> infos;
};
DenseChunks ReadDenseChunks(const Workspace& workspace, int epsg);

// An external point cloud (multibeam, laser) in CRS coordinates: a PLY with
// x, y, z vertex properties (float or double), or an XYZ text file (three
// numbers per line separated by spaces, tabs or commas; '#' comments).
// Throws IoError, InputError naming the line of a bad XYZ record.
std::vector<Eigen::Vector3d> ReadPointFile(const std::string& path);

}  // namespace seamap
