#include <iostream>

#include "seamap/core/command.h"
#include "seamap/pipeline/run.h"

namespace seamap {

void AddRunCommand(CLI::App* app) {
  auto options = std::make_shared<RunOptions>();
  CLI::App* sub = app->add_subcommand(
      "run", "Run the whole pipeline on a survey (Snakemake): only what changed since the last run is redone");
  sub->add_option("MISSION", options->mission, "Mission folder, ACFR folder or KITTI sequence")->required();
  sub->add_option("--out", options->out, "Output folder OUT (products in OUT/products)")->required();
  sub->add_option("--config", options->config, "Run configuration (YAML; see configs/default.yaml)");
  sub->add_option("--set", options->overrides, "Override one option: section.key=value (repeatable)");
  sub->add_option("--cores", options->cores, "Cores to use (0 = all)")->capture_default_str();
  sub->add_option("--profile", options->profile, "local | slurm")->capture_default_str();
  sub->add_option("--until", options->until, "Stop after this stage");
  sub->add_flag("--dry-run", options->dry_run, "Show what would run; run nothing");
  sub->callback([options] { RunPipeline(*options); });

  CLI::App* config = app->add_subcommand("config", "Print the run configuration's options");
  config->add_flag("--defaults", "Every option with its default, unit, range and doc (configs/default.yaml)")
      ->required();
  config->callback([] { std::cout << RunConfig::DefaultsYaml(); });

  CLI::App* files = app->add_subcommand("stage-files", "Print the files each stage writes (JSON; used by the workflow)");
  files->group("");  // internal: hidden from the help list
  auto dense_chunks = std::make_shared<int>(0);
  files->add_option("--dense-chunks", *dense_chunks, "Chunks of the dense stage to list");
  files->callback([dense_chunks] { std::cout << StageFiles(*dense_chunks).dump() << std::endl; });
}

}  // namespace seamap
