#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/ortho/ortho.h"

namespace seamap {

void AddOrthoCommand(CLI::App* app) {
  struct Args {
    OrthoOptions options;
    std::string out;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "ortho", "The orthomosaic (after dem): every DEM cell coloured from the best views, blended; an RGBA COG");
  sub->add_option("--out", a->out, "Output folder OUT of seamap dem (writes OUT/products/ortho.tif, ortho.png)")
      ->required();
  a->flags = std::make_unique<TableFlags>(sub, OrthoOptions::Table().Bind(&a->options));
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    RunOrtho(a->options, Workspace(a->out));
  });
}

}  // namespace seamap
