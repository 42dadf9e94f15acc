#include "seamap/formats/workspace.h"

#include <fmt/format.h>

#include "seamap/core/error.h"

namespace seamap {

std::string DenseFiles::ChunkId(int chunk) { return fmt::format("{:04d}", chunk); }

Workspace::Workspace(fs::path root) : root_(NormalizedPath(root)) {}

std::vector<fs::path> Workspace::IngestOutputs() const {
  const IngestFiles i = Ingest();
  const ProductFiles p = Products();
  return {i.MissionInfo(), i.Rig(),        i.Images(),   i.Ring(),          i.RingImages(),
          i.PosePriors(),  i.Fixes(),      i.Navigation(), i.NavDiagnostics(), i.Manifest(),
          p.TrajectoryNavigationCsv(), p.TrajectoryNavigationGeojson()};
}

void Workspace::CreateDirectories() const {
  for (const fs::path& dir : {root_, WorkDir(), ProductsDir()}) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw IoError(dir.string(), "cannot create folder: " + ec.message());
  }
}

}  // namespace seamap
