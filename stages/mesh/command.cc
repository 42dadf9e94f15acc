#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/mesh/mesh.h"

namespace seamap {

void AddMeshCommand(CLI::App* app) {
  struct Args {
    MeshOptions options;
    std::string out, tile;
    bool plan = false, merge = false;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand(
      "mesh", "The terrain mesh (after dem and ortho): the DEM's grid (or the dense clouds' Poisson surface) decimated to "
              "a bound; georeferenced PLY, textured OBJ, levels of detail, preview");
  sub->add_option("--out", a->out, "Output folder OUT of seamap dem (writes OUT/products/mesh.*, tiles/)")
      ->required();
  // The workflow's jobs: one step of the stage each (OUT/work/mesh holds their files).
  auto* plan = sub->add_flag("--plan", a->plan, "Only plan the build tiles (and sort surface points into them)");
  auto* tile = sub->add_option("--tile", a->tile, "Only build one build tile's surface (<bi>_<bj>)")->excludes(plan);
  sub->add_flag("--merge", a->merge, "Only texture the built tiles and write the products")->excludes(plan, tile);
  a->flags = std::make_unique<TableFlags>(sub, MeshOptions::Table().Bind(&a->options));
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    const Workspace workspace(a->out);
    if (a->plan) {
      RunMeshPlan(a->options, workspace);
    } else if (!a->tile.empty()) {
      RunMeshTile(a->options, workspace, a->tile);
    } else if (a->merge) {
      MergeMesh(a->options, workspace);
    } else {
      RunMesh(a->options, workspace);
    }
  });
}

}  // namespace seamap
