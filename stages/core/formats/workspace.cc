#include "seamap/formats/workspace.h"

#include <fmt/format.h>

#include "seamap/core/error.h"

namespace seamap {

std::string DenseFiles::ChunkId(int chunk) { return fmt::format("{:04d}", chunk); }

Workspace::Workspace(fs::path root) : root_(NormalizedPath(root)) {}

std::vector<fs::path> Workspace::IngestOutputs() const {
  const IngestFiles i = Ingest();
  const ProductFiles p = Products();
  return {i.MissionInfo(),
          i.Rig(),
          i.Images(),
          i.Ring(),
          i.RingImages(),
          i.PosePriors(),
          i.Fixes(),
          i.Navigation(),
          i.NavDiagnostics(),
          i.SkippedImages(),
          i.Manifest(),
          p.TrajectoryNavigationCsv(),
          p.TrajectoryNavigationGeojson()};
}

std::vector<fs::path> Workspace::OdometryInputs() const {
  const IngestFiles i = Ingest();
  return {i.MissionInfo(), i.Rig(), i.Images(), i.PosePriors(), i.Ring(), i.RingImages()};
}

std::vector<fs::path> Workspace::LoopsInputs() const {
  const IngestFiles i = Ingest();
  return {i.Images(),
          i.Rig(),
          i.PosePriors(),
          i.Fixes(),
          i.Navigation(),
          Odometry().Edges(),
          Products().TrajectoryOdometry()};
}

std::vector<fs::path> Workspace::OptimizeInputs() const {
  std::vector<fs::path> in = LoopsInputs();
  for (const fs::path& p : {Ingest().MissionInfo(), Ingest().SkippedImages(), Odometry().Tracks(), Loops().Tracks(),
                            Products().Loops()}) {
    in.push_back(p);
  }
  return in;
}

std::vector<fs::path> Workspace::DenseInputs() const {
  return {Ingest().MissionInfo(), Ingest().Images(), Optimize().Poses(), Optimize().Rig()};
}

std::vector<fs::path> Workspace::DemInputs() const { return {Ingest().MissionInfo(), Dense().Manifest()}; }

std::vector<fs::path> Workspace::OrthoInputs() const {
  return {Ingest().MissionInfo(), Ingest().Images(), Optimize().Poses(), Optimize().Rig(), Products().Dem()};
}

std::vector<fs::path> Workspace::MeshInputs() const {
  return {Ingest().MissionInfo(), Ingest().Images(), Optimize().Poses(), Optimize().Rig(),
          Dense().Manifest(),     Products().Dem(),  Products().Ortho(), Ortho().Manifest()};
}

std::vector<fs::path> Workspace::ReportInputs() const {
  std::vector<fs::path> in;
  for (const auto& outputs : {IngestOutputs(), OdometryOutputs(), LoopsOutputs(), OptimizeOutputs(), DenseOutputs(),
                              DemOutputs(), OrthoOutputs(), MeshOutputs()}) {
    in.insert(in.end(), outputs.begin(), outputs.end());
  }
  return in;
}

void Workspace::CreateDirectories() const {
  for (const fs::path& dir : {root_, WorkDir(), ProductsDir()}) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw IoError(dir.string(), "cannot create folder: " + ec.message());
  }
}

}  // namespace seamap
