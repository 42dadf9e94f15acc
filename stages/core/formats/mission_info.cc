#include "seamap/formats/mission_info.h"

#include <yaml-cpp/yaml.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "core/yaml_file.h"

namespace seamap {

const char* MissionSourceName(MissionSource source) {
  switch (source) {
    case MissionSource::kMission: return "mission";
    case MissionSource::kAcfr: return "acfr";
    case MissionSource::kKitti: return "kitti";
  }
  return "?";
}

void WriteMissionInfo(const MissionInfo& info, const std::string& path) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "seamap_format" << YAML::Value << "mission_info";
  out << YAML::Key << "format_version" << YAML::Value << MissionInfo::kFormatVersion;
  out << YAML::Key << "name" << YAML::Value << info.name;
  out << YAML::Key << "source" << YAML::Value << MissionSourceName(info.source);
  out << YAML::Key << "input_path" << YAML::Value << info.input_path;
  out << YAML::Key << "georeferenced" << YAML::Value << info.georeferenced;
  if (info.georeferenced) {
    out << YAML::Key << "origin" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "latitude_deg" << YAML::Value << info.origin.latitude_deg;
    out << YAML::Key << "longitude_deg" << YAML::Value << info.origin.longitude_deg;
    out << YAML::Key << "height_m" << YAML::Value << info.origin.height_m;
    out << YAML::EndMap;
    out << YAML::Key << "crs" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "utm_zone" << YAML::Value << info.utm.zone;
    out << YAML::Key << "hemisphere" << YAML::Value << (info.utm.north ? "N" : "S");
    out << YAML::Key << "epsg" << YAML::Value << info.utm.Epsg();
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  WriteFileAtomic(path, std::string(out.c_str()) + "\n");
}

MissionInfo ReadMissionInfo(const std::string& path) {
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root["seamap_format"] || root["seamap_format"].as<std::string>("") != "mission_info") {
    throw FormatError(path, "not a seamap mission_info file (key seamap_format: mission_info expected)");
  }
  if (root["format_version"].as<int>(-1) != MissionInfo::kFormatVersion) {
    throw FormatError(path, "format_version " + root["format_version"].as<std::string>("?") + ", this seamap reads " +
                                std::to_string(MissionInfo::kFormatVersion));
  }
  try {
    MissionInfo info;
    info.name = root["name"].as<std::string>();
    const std::string source = root["source"].as<std::string>();
    if (source == "mission") info.source = MissionSource::kMission;
    else if (source == "acfr") info.source = MissionSource::kAcfr;
    else if (source == "kitti") info.source = MissionSource::kKitti;
    else throw InputError(path, root["source"].Mark().line + 1, "unknown source '" + source + "'");
    info.input_path = root["input_path"].as<std::string>();
    info.georeferenced = root["georeferenced"].as<bool>();
    if (info.georeferenced) {
      info.origin.latitude_deg = root["origin"]["latitude_deg"].as<double>();
      info.origin.longitude_deg = root["origin"]["longitude_deg"].as<double>();
      info.origin.height_m = root["origin"]["height_m"].as<double>();
      info.utm.zone = root["crs"]["utm_zone"].as<int>();
      info.utm.north = root["crs"]["hemisphere"].as<std::string>() == "N";
    }
    return info;
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, "malformed mission_info: " + e.msg);
  }
}

}  // namespace seamap
