#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/dem/dem.h"

namespace seamap {

void AddDemCommand(CLI::App* app) {
  struct Args {
    DemOptions options;
    OptionTable table{"dem"};
    std::string out;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  a->options.Bind(&a->table);
  CLI::App* sub = app->add_subcommand(
      "dem", "The DEM (after dense): fused elevation, sigma, count and source as a COG; hillshade, traversability");
  sub->add_option("--out", a->out, "Output folder OUT of seamap dense (writes OUT/products/dem.tif and the rest)")
      ->required();
  a->flags = std::make_unique<TableFlags>(sub, a->table);
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    RunDem(a->options, Workspace(a->out));
  });
}

}  // namespace seamap
