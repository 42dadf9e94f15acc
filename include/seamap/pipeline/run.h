// `seamap run`: the one command a user types. Validates the run configuration
// (defaults < --config file < --set overrides; unknown keys are errors), checks
// the mission, writes the effective configuration to OUT and drives the
// Snakemake workflow in pipeline/ so that only what changed reruns.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamap/core/options.h"
#include "seamap/dem/dem.h"
#include "seamap/dense/dense.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/loops/loops.h"
#include "seamap/graph/mission_graph.h"
#include "seamap/mesh/mesh.h"
#include "seamap/ortho/ortho.h"
#include "seamap/pipeline/stages.h"
#include "seamap/report/report.h"

namespace seamap {

// Per-job resources by stage (`resources.<stage>.cores`, `.mem_mb`,
// `.time_min`): threads locally, the request on a cluster. The stages and
// their defaults are the registry's (pipeline/stages.h); a single-threaded
// stage has no cores.
struct ResourceOptions {
  std::map<std::string, JobResources> jobs;

  ResourceOptions();
  const JobResources& For(const std::string& stage) const { return jobs.at(stage); }
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Job submission behaviour of the workflow.
struct ClusterOptions {
  int retries, latency_wait_s, max_jobs, lock_wait_s;

  ClusterOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Every configurable option of a run, by section.
struct RunConfig {
  IngestOptions ingest;
  OdometryOptions odometry;
  LoopOptions loops;             // its mission-graph options are the `optimize` section's
  OptimizeOptions optimize;
  DenseOptions dense;
  DemOptions dem;
  OrthoOptions ortho;
  MeshOptions mesh;
  ReportOptions report;
  ResourceOptions resources;
  ClusterOptions cluster;

  // The sections: the stages' (in workflow order, from the registry), then
  // resources and cluster, each its table bound to this config's member.
  std::vector<BoundOptions> Sections();
  // Applies a YAML file (may be empty: defaults only) and `key.path=value`
  // overrides; throws OptionError/InputError naming the key path (and file:line).
  void Load(const std::string& config_file, const std::vector<std::string>& overrides);
  // {"ingest": {...}, "odometry": {...}, "loops": {...}, "optimize": {...}, "resources": {...}, "cluster": {...}}.
  nlohmann::json Values();
  bool Check(std::string* why) const;
  // Every section with its defaults, units, ranges and docs: configs/default.yaml.
  static std::string DefaultsYaml();
};

struct RunOptions {
  std::string mission;                 // mission, ACFR or KITTI folder
  std::string out;                     // output folder OUT
  std::string config;                  // run configuration file (optional)
  std::vector<std::string> overrides;  // "section.key=value"
  int cores = 0;                       // 0 = all cores of this machine
  std::string profile = "local";       // local | slurm
  std::string until;                   // stop after this stage (empty: all)
  bool dry_run = false;                // show what would run, run nothing

  bool Check(std::string* why) const;
};

// Runs the workflow. Throws OptionError for bad options, seamap::Error for an
// invalid mission (before anything is started) and when a job fails (naming
// it; completed jobs' outputs are kept for the next run).
void RunPipeline(const RunOptions& options);

// The stage files the workflow declares, relative to OUT: {"ingest":
// {"inputs": [...], "outputs": [...]}, ..., "report": {...}} (the registry's,
// from formats/workspace.h); "dense" also has "chunk_outputs" (patterns with
// the wildcard {chunk}) and "chunks" (the ids of `dense_chunks` chunks), "dem"
// and "mesh" their steps' files.
nlohmann::json StageFiles(int dense_chunks = 0);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap run`, `seamap config` and the helper `seamap stage-files`.
void AddRunCommand(CLI::App* app);
}  // namespace seamap
