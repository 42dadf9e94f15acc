// work/ingest/mission_info.yaml: where the survey came from, its local NED
// origin and the output CRS (UTM zone with EPSG code).
#pragma once

#include <string>

#include "seamap/geo/geodesy.h"

namespace seamap {

enum class MissionSource { kMission, kAcfr, kKitti };
const char* MissionSourceName(MissionSource source);

struct MissionInfo {
  static constexpr int kFormatVersion = 1;
  std::string name;
  MissionSource source = MissionSource::kMission;
  std::string input_path;     // absolute path of the mission folder
  bool georeferenced = true;  // false: camera-only survey (world = first left camera frame)
  GeodeticPoint origin;       // local NED origin (when georeferenced)
  UtmZone utm;                // output CRS (when georeferenced)
};

void WriteMissionInfo(const MissionInfo& info, const std::string& path);
// Throws FormatError/InputError naming the file and key.
MissionInfo ReadMissionInfo(const std::string& path);

}  // namespace seamap
