// Readers of the three survey layouts `seamap ingest` accepts, each producing
// the same in-memory survey (validated, nothing written).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/ingest/ingest.h"

namespace seamap::ingest {

struct Survey {
  MissionInfo info;
  RigFile rig;
  std::vector<ImagePair> pairs;
  // The camera ring, when the mission has one: each camera in the vehicle
  // frame, and its images of each pair (the line of each in `ring_source`).
  std::vector<RingCamera> ring;
  std::vector<RingFrame> ring_frames;
  std::vector<long> ring_lines;
  std::string ring_source;
  std::vector<PosePrior> priors;  // one per pair
  std::vector<long> pair_lines;   // line of each pair in `pair_source` (0 when not from a file)
  std::string pair_source;        // the file that listed the pairs (for messages)
  std::vector<fs::path> inputs;   // for the manifest
  std::vector<PositionFix> fixes;  // every absolute fix, with the gate's decision
  std::vector<PosePrior> navigation;  // the navigation solution at its own rate (work/ingest/navigation.csv)
  nlohmann::json nav_diagnostics = nlohmann::json::object();
  int num_fixes_used = 0;
  int num_fixes_rejected = 0;
  double distance_m = 0.0;
};

// Mission info of a georeferenced survey at `origin`; a origin outside UTM's
// range throws InputError naming `origin_file`.
MissionInfo GeoreferencedInfo(const std::string& name, MissionSource source, const fs::path& folder,
                              const GeodeticPoint& origin, const fs::path& origin_file);

// Which layout a folder holds; throws InputError when it is none of them.
MissionSource DetectSource(const fs::path& folder);

Survey LoadMission(const fs::path& folder, const IngestOptions& options);
Survey LoadAcfr(const fs::path& folder, const IngestOptions& options);
Survey LoadKitti(const fs::path& folder, const IngestOptions& options);

// Every image is a regular PNG, JPEG or TIFF of 8- or 16-bit pixels and the
// calibrated size. `decode`: each is also decoded whole (a truncated or
// corrupted file fails) and no pair's right image is the same picture as its
// left (unless both are uniform); else only the headers are read (the
// `seamap run` pre-check: ingest, its first job, decodes). On `threads`
// threads (0: all cores); the first bad image in index order is an
// InputError naming it, its index line and why.
void CheckImages(const Survey& survey, int threads, bool decode);

}  // namespace seamap::ingest
