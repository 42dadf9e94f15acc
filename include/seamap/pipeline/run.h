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
struct ResourceOptions {
  int ingest_cores = 1;       // cores of the ingest job, >= 1
  int ingest_mem_mb = 2000;   // memory of the ingest job (MB), >= 100
  int ingest_time_min = 30;   // wall-time limit of the ingest job (minutes), >= 1
  int odometry_cores = 2;       // cores of the odometry job (image decoding overlaps the rest), >= 1
  int odometry_mem_mb = 4000;   // memory of the odometry job (MB), >= 100
  int odometry_time_min = 120;  // wall-time limit of the odometry job (minutes), >= 1
  int loops_cores = 2;          // cores of the loops job (features and matching run in parallel), >= 1
  int loops_mem_mb = 4000;      // memory of the loops job (MB), >= 100
  int loops_time_min = 240;     // wall-time limit of the loops job (minutes), >= 1
  int optimize_cores = 1;       // cores of the optimize job (optimize.threads), >= 1
  int optimize_mem_mb = 4000;   // memory of the optimize job (MB), >= 100
  int optimize_time_min = 120;  // wall-time limit of the optimize job (minutes), >= 1
  int dense_cores = 2;          // cores of each dense chunk job (dense.threads), >= 1
  int dense_mem_mb = 4000;      // memory of each dense chunk job (MB), >= 100
  int dense_time_min = 120;     // wall-time limit of each dense chunk job (minutes), >= 1
  int dem_mem_mb = 4000;        // memory of each dem job: bin, tile, merge (MB; bounded by dem.buffer_mb, dem.tile_cells), >= 100
  int dem_time_min = 120;       // wall-time limit of each dem job (minutes), >= 1
  int ortho_mem_mb = 4000;      // memory of the ortho job (MB; a tile and the image cache), >= 100
  int ortho_time_min = 120;     // wall-time limit of the ortho job (minutes), >= 1
  int mesh_cores = 2;           // cores of the mesh job, >= 1
  int mesh_mem_mb = 4000;       // memory of the mesh job (MB; four build tiles, not the survey), >= 100
  int mesh_time_min = 120;      // wall-time limit of the mesh job (minutes), >= 1

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
};

// Job submission behaviour of the workflow.
struct ClusterOptions {
  int retries = 2;          // resubmissions of a failed job before the run fails, [0, 10]
  int latency_wait_s = 10;  // seconds to wait for outputs on a shared file system, [0, 600]
  int max_jobs = 50;        // jobs submitted at once, >= 1

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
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

  // Applies a YAML file (may be empty: defaults only) and `key.path=value`
  // overrides; throws OptionError/InputError naming the key path (and file:line).
  void Load(const std::string& config_file, const std::vector<std::string>& overrides);
  // {"ingest": {...}, "odometry": {...}, "loops": {...}, "optimize": {...}, "resources": {...}, "cluster": {...}}.
  nlohmann::json Values();
  bool Check(std::string* why) const;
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
