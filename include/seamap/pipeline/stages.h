// The pipeline's stages, declared once: per stage its name (the subcommand,
// its work folder, its config section and its workflow rule), its help, its
// options table, the files it reads (other stages' outputs) and writes, its
// jobs' default resources and its runtime needs. The command line, the run
// configuration, `--until`, `seamap stage-files` (the workflow's inputs and
// outputs) and the resource defaults all derive from this list.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace CLI {
class App;
}

namespace seamap {

struct RunConfig;

// A job's request: threads locally, the request on a cluster.
struct JobResources {
  int cores = 1;  // 0: the stage is single-threaded (no cores option)
  int mem_mb = 4000;
  int time_min = 120;
};

struct StageSpec {
  std::string name;  // subcommand, OUT/work/<name>, config section, workflow rule
  std::string help;  // one line for `seamap --help`
  std::string after; // the stage that must have run before it ("" for the first)
  // The files it reads of earlier stages (relative to the workspace given),
  // and the files it writes; per-chunk and per-tile step files aside.
  std::vector<fs::path> (Workspace::*inputs)() const;
  std::vector<fs::path> (Workspace::*outputs)() const;
  JobResources resources;        // the defaults of `resources.<name>`
  std::string resources_doc;     // what a job of this stage holds in memory (the resources' docs)
  bool huge_pages = false;       // handles images and point clouds: malloc asks for transparent huge pages
  // Run alone, it takes whatever earlier stages wrote (the report: a section
  // per stage that has run) instead of requiring every input.
  bool partial_inputs = false;
  const OptionTable& (*options)();
  BoundOptions (*bind)(RunConfig* config);  // its section of a run configuration
  // Registers `seamap <name>`: --out, the option table's flags, the steps.
  std::function<void(CLI::App*, const StageSpec&)> add_command;
};

// The stages in workflow order.
const std::vector<StageSpec>& Stages();
// The stage called `name`, nullptr when there is none.
const StageSpec* FindStage(const std::string& name);
// The stage whose outputs hold `file` (a path under `workspace`), nullptr when none.
const StageSpec* StageWriting(const Workspace& workspace, const fs::path& file);

// Registers every stage's subcommand.
void AddStageCommands(CLI::App* app);

}  // namespace seamap
