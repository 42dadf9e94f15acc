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
  std::vector<PosePrior> priors;      // one per pair
  std::vector<long> pair_lines;       // line of each pair in `pair_source` (0 when not from a file)
  std::string pair_source;            // the file that listed the pairs (for messages)
  fs::path rig_source;                // the stereo calibration file (for messages)
  std::vector<fs::path> inputs;       // for the manifest
  std::vector<PositionFix> fixes;     // every absolute fix, with the gate's decision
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

// What the image checks look for (ingest's options, docs in its table).
struct ImageLimits {
  bool decode = true;          // false: the headers only (the `seamap run` pre-check)
  bool stop_at_first = false;  // the policy is to fail: no need to look past the first bad pair
  double blank_contrast = 0, saturated_fraction = 1, epipolar_tolerance_px = 0, min_epipolar_fraction = 0;
  double max_range_ratio = 0;  // stereo against altitude ranges (ingest.max_range_ratio); 0: no check
};
// A pair with a bad image: the image, and why (its index line included).
struct BadPair {
  size_t pair = 0;  // in survey.pairs
  std::string path, why;
  bool ring = false;  // an image of the camera ring's row, not of the pair
};

// Every image is a regular PNG, JPEG or TIFF of 8- or 16-bit pixels and the
// calibrated size. With `decode`, each is also decoded whole (a truncated or
// corrupted file is bad), carries a picture (not blank or saturated), a
// pair's right image is not its left one, and the pair matches epipolarly
// (a sparse check: corners tracked from left to right on their epipolar
// lines), and the stereo ranges of those corners agree with the ones the
// navigation's altitude predicts (an InputError naming the calibration file
// when they do not). On `threads` threads (0: all cores). Returns the bad
// pairs in index order, each with its first problem.
std::vector<BadPair> CheckImages(const Survey& survey, int threads, const ImageLimits& limits);

}  // namespace seamap::ingest
