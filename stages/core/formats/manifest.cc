#include "seamap/formats/manifest.h"

#include <chrono>
#include <fstream>

#include "seamap/core/error.h"
#include "seamap/core/version.h"

namespace seamap {
namespace {
constexpr uintmax_t kHashLimitBytes = 16u << 20;

nlohmann::json Describe(const fs::path& path) {
  nlohmann::json j = {{"path", path.string()}};
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    uintmax_t bytes = 0, files = 0;
    for (const auto& e : fs::recursive_directory_iterator(path)) {
      if (e.is_regular_file()) {
        bytes += e.file_size();
        ++files;
      }
    }
    j["files"] = files;
    j["bytes"] = bytes;
  } else if (fs::is_regular_file(path, ec)) {
    const uintmax_t size = fs::file_size(path);
    j["bytes"] = size;
    const auto mtime = fs::last_write_time(path).time_since_epoch();
    j["mtime_ns"] = std::chrono::duration_cast<std::chrono::nanoseconds>(mtime).count();
    if (size <= kHashLimitBytes) j["fnv1a64"] = FileChecksum(path);
  } else {
    j["missing"] = true;
  }
  return j;
}
}  // namespace

void WriteStageManifest(const StageManifest& m, const fs::path& path) {
  nlohmann::json j;
  j["seamap_format"] = "manifest";
  j["format_version"] = StageManifest::kFormatVersion;
  j["stage"] = m.stage;
  j["seamap_version"] = SeamapVersion();
  j["inputs"] = nlohmann::json::array();
  for (const auto& p : m.inputs) j["inputs"].push_back(Describe(p));
  j["outputs"] = nlohmann::json::array();
  for (const auto& p : m.outputs) j["outputs"].push_back(p.string());
  j["options"] = m.options;
  j["summary"] = m.summary;
  j["wall_time_s"] = m.wall_time_s;
  WriteFileAtomic(path, j.dump(2) + "\n");
}

nlohmann::json ReadJsonFile(const fs::path& path) {
  try {
    return nlohmann::json::parse(ReadTextFile(path));
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(path.string(), std::string("not valid JSON: ") + e.what());
  }
}

}  // namespace seamap
