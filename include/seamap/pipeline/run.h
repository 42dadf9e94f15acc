// `seamap run`: the one command a user types. Validates the run configuration
// (defaults < --config file < --set overrides; unknown keys are errors), checks
// the mission, writes the effective configuration to OUT and drives the
// Snakemake workflow in pipeline/ so that only what changed reruns.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamap/core/options.h"
#include "seamap/dem/dem.h"
#include "seamap/dense/dense.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/loops.h"
#include "seamap/optimize/mission_graph.h"
#include "seamap/mesh/mesh.h"
#include "seamap/ortho/ortho.h"
#include "seamap/report/report.h"

namespace seamap {

// Per-rule resources for the cluster profile (and threads locally).
// Options: the tables in pipeline/run.cc.
struct ResourceOptions {
  int ingest_cores, ingest_mem_mb, ingest_time_min;
  int odometry_cores, odometry_mem_mb, odometry_time_min;
  int loops_cores, loops_mem_mb, loops_time_min;
  int optimize_cores, optimize_mem_mb, optimize_time_min;
  int dense_cores, dense_mem_mb, dense_time_min;
  int dem_mem_mb, dem_time_min;
  int ortho_mem_mb, ortho_time_min;
  int mesh_cores, mesh_mem_mb, mesh_time_min;

  ResourceOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Job submission behaviour of the workflow.
struct ClusterOptions {
  int retries, latency_wait_s, max_jobs;

  ClusterOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

// Every configurable option of a run, by section.
struct RunConfig {
  IngestOptions ingest;
  OdometryOptions odometry;
  LoopOptions loops;             // its mission-graph options are the `optimize` section's
  MissionGraphOptions optimize;
  DenseOptions dense;
  DemOptions dem;
  OrthoOptions ortho;
  MeshOptions mesh;
  ReportOptions report;
  ResourceOptions resources;
  ClusterOptions cluster;

  // The sections in workflow order, each its table bound to this config's member.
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

// The stage files the workflow declares, relative to OUT:
// {"ingest": {"outputs": [...]}, ..., "report": {...}} (from formats/workspace.h);
// "dense" also has "chunk_outputs" (patterns with the wildcard {chunk}) and
// "chunks" (the ids of `dense_chunks` chunks).
nlohmann::json StageFiles(int dense_chunks = 0);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap run` and the helper `seamap stage-files`.
void AddRunCommand(CLI::App* app);
}  // namespace seamap
