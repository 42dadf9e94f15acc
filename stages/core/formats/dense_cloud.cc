#include "seamap/formats/dense_cloud.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/ply_io.h>

#include "seamap/core/error.h"
#include "seamap/formats/manifest.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {

// The PLY's vertex layout: x y z rgb sigma sigma_pose pair (28 bytes).
pcl::PCLPointField Field(const std::string& name, uint32_t offset, uint8_t type) {
  pcl::PCLPointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = type;
  f.count = 1;
  return f;
}

const pcl::PCLPointField* FindField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const pcl::PCLPointField& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

}  // namespace

void DenseCloud::Append(const DenseCloud& other) {
  SEAMAP_CHECK(other.offset_m == offset_m || other.size() == 0);
  xyz.insert(xyz.end(), other.xyz.begin(), other.xyz.end());
  rgb.insert(rgb.end(), other.rgb.begin(), other.rgb.end());
  sigma_m.insert(sigma_m.end(), other.sigma_m.begin(), other.sigma_m.end());
  sigma_pose_m.insert(sigma_pose_m.end(), other.sigma_pose_m.begin(), other.sigma_pose_m.end());
  pair.insert(pair.end(), other.pair.begin(), other.pair.end());
}

void WriteDenseCloud(const DenseCloud& cloud, nlohmann::json info, const std::string& ply_path,
                     const std::string& info_path) {
  const size_t n = cloud.size();
  SEAMAP_CHECK(cloud.rgb.size() == n && cloud.sigma_m.size() == n && cloud.sigma_pose_m.size() == n &&
               cloud.pair.size() == n);
  pcl::PCLPointCloud2 blob;
  blob.fields = {Field("x", 0, pcl::PCLPointField::FLOAT32),      Field("y", 4, pcl::PCLPointField::FLOAT32),
                 Field("z", 8, pcl::PCLPointField::FLOAT32),      Field("rgb", 12, pcl::PCLPointField::FLOAT32),
                 Field("sigma", 16, pcl::PCLPointField::FLOAT32), Field("sigma_pose", 20, pcl::PCLPointField::FLOAT32),
                 Field("pair", 24, pcl::PCLPointField::INT32)};
  blob.point_step = 28;
  blob.height = 1;
  blob.width = static_cast<uint32_t>(n);
  blob.row_step = blob.point_step * blob.width;
  blob.is_dense = true;
  blob.data.resize(static_cast<size_t>(blob.row_step));
  for (size_t i = 0; i < n; ++i) {
    uint8_t* p = blob.data.data() + i * blob.point_step;
    std::memcpy(p, cloud.xyz[i].data(), 12);
    const uint32_t rgb = (uint32_t{cloud.rgb[i][0]} << 16) | (uint32_t{cloud.rgb[i][1]} << 8) | cloud.rgb[i][2];
    std::memcpy(p + 12, &rgb, 4);
    std::memcpy(p + 16, &cloud.sigma_m[i], 4);
    std::memcpy(p + 20, &cloud.sigma_pose_m[i], 4);
    std::memcpy(p + 24, &cloud.pair[i], 4);
  }
  info["format"] = "seamap dense_cloud";
  info["version"] = kDenseCloudFormatVersion;
  info["offset_m"] = {cloud.offset_m.x(), cloud.offset_m.y(), cloud.offset_m.z()};
  info["points"] = n;
  AtomicFile ply(ply_path), sidecar(info_path);
  pcl::PLYWriter writer;
  // No camera element: MeshLab and CloudCompare read a plain vertex list.
  if (writer.writeBinary(ply.temp_path().string(), blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(),
                         false) != 0) {
    throw IoError(ply_path, "PCL failed to write the PLY");
  }
  sidecar.stream() << info.dump(1) << '\n';
  ply.Commit();
  sidecar.Commit();
}

nlohmann::json ReadDenseCloudInfo(const std::string& info_path) {
  const nlohmann::json info = ReadJsonFile(info_path);
  if (info.value("format", "") != "seamap dense_cloud") throw FormatError(info_path, "not a seamap dense cloud sidecar");
  if (info.value("version", 0) != kDenseCloudFormatVersion) {
    throw FormatError(info_path, "format version " + info.value("version", nlohmann::json(0)).dump() + ", expected " +
                                     std::to_string(kDenseCloudFormatVersion));
  }
  if (!info.contains("offset_m") || !info["offset_m"].is_array() || info["offset_m"].size() != 3) {
    throw FormatError(info_path, "offset_m: expected [x, y, z]");
  }
  return info;
}

DenseCloud ReadDenseCloud(const std::string& ply_path, const std::string& info_path, nlohmann::json* info_out) {
  const nlohmann::json info = ReadDenseCloudInfo(info_path);
  if (!fs::exists(ply_path)) throw IoError(ply_path, "does not exist");
  pcl::PCLPointCloud2 blob;
  pcl::PLYReader reader;
  if (reader.read(ply_path, blob) != 0) throw IoError(ply_path, "PCL cannot read it as a PLY");
  DenseCloud cloud;
  for (int k = 0; k < 3; ++k) cloud.offset_m[k] = info["offset_m"][k].get<double>();
  const size_t n = static_cast<size_t>(blob.width) * blob.height;
  const pcl::PCLPointField *x = FindField(blob, "x"), *y = FindField(blob, "y"), *z = FindField(blob, "z"),
                           *rgb = FindField(blob, "rgb") ? FindField(blob, "rgb") : FindField(blob, "rgba"),
                           *sigma = FindField(blob, "sigma"), *sigma_pose = FindField(blob, "sigma_pose"),
                           *pair = FindField(blob, "pair");
  const std::pair<const pcl::PCLPointField*, const char*> required[] = {
      {x, "x"}, {y, "y"}, {z, "z"}, {rgb, "red/green/blue"}, {sigma, "sigma"}, {sigma_pose, "sigma_pose"}, {pair, "pair"}};
  for (const auto& [f, name] : required) {
    if (!f) throw FormatError(ply_path, std::string("vertex property '") + name + "' missing");
  }
  for (const pcl::PCLPointField* f : {x, y, z, sigma, sigma_pose}) {
    if (f->datatype != pcl::PCLPointField::FLOAT32) throw FormatError(ply_path, "property '" + f->name + "': expected float");
  }
  if (pair->datatype != pcl::PCLPointField::INT32) throw FormatError(ply_path, "property 'pair': expected int");
  if (info.value("points", size_t{0}) != n) {
    throw FormatError(ply_path, "holds " + std::to_string(n) + " points, its sidecar " + info_path + " says " +
                                    info.value("points", nlohmann::json(0)).dump());
  }
  cloud.xyz.resize(n);
  cloud.rgb.resize(n);
  cloud.sigma_m.resize(n);
  cloud.sigma_pose_m.resize(n);
  cloud.pair.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = blob.data.data() + i * blob.point_step;
    std::memcpy(&cloud.xyz[i].x(), p + x->offset, 4);
    std::memcpy(&cloud.xyz[i].y(), p + y->offset, 4);
    std::memcpy(&cloud.xyz[i].z(), p + z->offset, 4);
    uint32_t c = 0;
    std::memcpy(&c, p + rgb->offset, 4);
    cloud.rgb[i] = {static_cast<uint8_t>(c >> 16), static_cast<uint8_t>(c >> 8), static_cast<uint8_t>(c)};
    std::memcpy(&cloud.sigma_m[i], p + sigma->offset, 4);
    std::memcpy(&cloud.sigma_pose_m[i], p + sigma_pose->offset, 4);
    std::memcpy(&cloud.pair[i], p + pair->offset, 4);
  }
  if (info_out) *info_out = info;
  return cloud;
}

std::vector<Eigen::Vector3d> ReadPointFile(const std::string& path) {
  if (!fs::exists(path)) throw IoError(path, "does not exist");
  std::vector<Eigen::Vector3d> points;
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".ply" || ext == ".PLY") {
    OpenInput(path);  // a regular file
    pcl::PCLPointCloud2 blob;
    pcl::PLYReader reader;
    if (reader.read(path, blob) != 0) throw IoError(path, "PCL cannot read it as a PLY");
    const pcl::PCLPointField* f[3] = {FindField(blob, "x"), FindField(blob, "y"), FindField(blob, "z")};
    for (const pcl::PCLPointField* field : f) {
      if (!field) throw FormatError(path, "vertex properties x, y and z expected");
      if (field->datatype != pcl::PCLPointField::FLOAT32 && field->datatype != pcl::PCLPointField::FLOAT64) {
        throw FormatError(path, "property '" + field->name + "': expected float or double");
      }
    }
    const size_t n = static_cast<size_t>(blob.width) * blob.height;
    points.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* p = blob.data.data() + i * blob.point_step;
      for (int a = 0; a < 3; ++a) {
        if (f[a]->datatype == pcl::PCLPointField::FLOAT64) {
          std::memcpy(&points[i][a], p + f[a]->offset, 8);
        } else {
          float v;
          std::memcpy(&v, p + f[a]->offset, 4);
          points[i][a] = v;
        }
      }
    }
    return points;
  }
  std::ifstream in = OpenInput(path);
  std::string line;
  for (long number = 1; std::getline(in, line); ++number) {
    for (char& c : line) {
      if (c == ',' || c == '\t' || c == ';') c = ' ';
    }
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    Eigen::Vector3d p;
    std::string extra;
    if (!(fields >> p.x())) {
      if (line.find_first_not_of(' ') == std::string::npos) continue;  // blank
      throw InputError(path, number, "expected three numbers x y z");
    }
    if (!(fields >> p.y() >> p.z()) || !p.allFinite()) throw InputError(path, number, "expected three numbers x y z");
    points.push_back(p);
  }
  if (points.empty()) throw InputError(path, 0, "no points");
  return points;
}

DenseChunks ReadDenseChunks(const Workspace& workspace, int epsg) {
  const fs::path manifest = workspace.Dense().Manifest();
  if (!fs::exists(manifest)) throw IoError(manifest.string(), "missing: run seamap dense first");
  const int chunks = nlohmann::json::parse(ReadTextFile(manifest))["summary"].value("chunks", 0);
  DenseChunks d;
  for (int k = 0; k < chunks; ++k) {
    d.clouds.push_back(workspace.Dense().Cloud(k));
    d.cloud_infos.push_back(workspace.Dense().CloudInfo(k));
    d.infos.push_back(ReadDenseCloudInfo(d.cloud_infos.back().string()));
    const int got = d.infos.back().value("epsg", 0);
    if (got != epsg) {
      throw FormatError(d.cloud_infos.back().string(), fmt::format("EPSG {} differs from the mission's {}", got, epsg));
    }
  }
  return d;
}

}  // namespace seamap
