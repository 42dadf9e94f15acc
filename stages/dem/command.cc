#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/dem/dem.h"

namespace seamap {

void AddDemCommand(CLI::App* app) {
  struct Args {
    DemOptions options;
    std::string out, bin, tile;
    bool plan = false, merge = false;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "dem", "The DEM (after dense): fused elevation, sigma, count and source as a COG; hillshade, traversability");
  sub->add_option("--out", a->out, "Output folder OUT of seamap dense (writes OUT/products/dem.tif and the rest)")
      ->required();
  // The workflow's jobs: one step of the stage each (OUT/work/dem holds their files).
  auto* bin = sub->add_option("--bin", a->bin, "Only bin one source by tile: chunk_<dense chunk id> or source_<index>");
  auto* plan = sub->add_flag("--plan", a->plan, "Only plan the grid and its tiles over the bins")->excludes(bin);
  auto* tile = sub->add_option("--tile", a->tile, "Only estimate one tile of the plan (<tx>_<ty>)")->excludes(bin, plan);
  sub->add_flag("--merge", a->merge, "Only merge the planned tiles into the products")->excludes(bin, plan, tile);
  a->flags = std::make_unique<TableFlags>(sub, DemOptions::Table().Bind(&a->options));
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    const Workspace workspace(a->out);
    if (!a->bin.empty()) {
      RunDemBin(a->options, workspace, a->bin);
    } else if (a->plan) {
      RunDemPlan(a->options, workspace);
    } else if (!a->tile.empty()) {
      RunDemTile(a->options, workspace, a->tile);
    } else if (a->merge) {
      MergeDem(a->options, workspace);
    } else {
      RunDem(a->options, workspace);
    }
  });
}

}  // namespace seamap
