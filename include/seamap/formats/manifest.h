// OUT/work/<stage>/manifest.json: what a stage read (paths, sizes, content
// hashes of small files), its effective options, its summary and wall time, so
// that a workflow can tell what is up to date and a user what made an output.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamap/core/fs.h"

namespace seamap {

struct StageManifest {
  static constexpr int kFormatVersion = 1;
  StageManifest() = default;
  // A stage's manifest with what it read and wrote and its effective options.
  StageManifest(std::string stage, std::vector<fs::path> inputs, std::vector<fs::path> outputs,
                nlohmann::json options)
      : stage(std::move(stage)), inputs(std::move(inputs)), outputs(std::move(outputs)), options(std::move(options)) {}
  std::string stage;
  std::vector<fs::path> inputs;   // files or folders (folders: every file below)
  std::vector<fs::path> outputs;
  nlohmann::json options = nlohmann::json::object();
  nlohmann::json summary = nlohmann::json::object();
  double wall_time_s = 0.0;
};

// Writes the manifest as JSON (inputs described with size, mtime and, for files
// up to 16 MiB, an FNV-1a 64 hash), atomically.
void WriteStageManifest(const StageManifest& manifest, const fs::path& path);

// A JSON file (a manifest, a sidecar, a plan). Throws IoError when it cannot
// be read, FormatError naming it when it is not JSON.
nlohmann::json ReadJsonFile(const fs::path& path);

}  // namespace seamap
