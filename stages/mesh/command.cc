#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/mesh/mesh.h"

namespace seamap {

void AddMeshCommand(CLI::App* app) {
  struct Args {
    MeshOptions options;
    OptionTable table{"mesh"};
    std::string out;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  a->options.Bind(&a->table);
  CLI::App* sub = app->add_subcommand(
      "mesh", "The terrain mesh (after dem and ortho): the DEM's grid (or the dense clouds' Poisson surface) decimated to "
              "a bound; georeferenced PLY, textured OBJ, levels of detail, preview");
  sub->add_option("--out", a->out, "Output folder OUT of seamap dem (writes OUT/products/mesh.*, tiles/)")
      ->required();
  a->flags = std::make_unique<TableFlags>(sub, a->table);
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    RunMesh(a->options, Workspace(a->out));
  });
}

}  // namespace seamap
