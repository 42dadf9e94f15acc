#include "seamap/core/command.h"
#include "seamap/ingest/ingest.h"

namespace seamap {
namespace {
struct IngestCommand {
  IngestOptions options;
  std::string out;
  bool no_fixes = false, no_check_images = false;
  std::unique_ptr<TableFlags> flags;
};
}  // namespace

void AddIngestCommand(CLI::App* app) {
  auto c = std::make_shared<IngestCommand>();
  CLI::App* sub = app->add_subcommand(
      "ingest", "Read and validate a survey (mission folder, ACFR folder or KITTI sequence); write pose priors");
  sub->add_option("MISSION", c->options.mission, "Mission folder, ACFR folder or KITTI odometry sequence folder")->required();
  sub->add_option("--out", c->out, "Output folder OUT (writes OUT/work/ingest and OUT/products)")->required();
  sub->add_flag("--no-fixes", c->no_fixes, "Same as --use-fixes false");
  sub->add_flag("--no-check-images", c->no_check_images, "Same as --check-images false");
  c->flags = std::make_unique<TableFlags>(sub, IngestOptions::Table().Bind(&c->options));
  sub->callback([c] {
    if (c->no_fixes) c->flags->Force("use_fixes", "false");
    if (c->no_check_images) c->flags->Force("check_images", "false");
    c->flags->Apply();
    CheckOptionsOrThrow(c->options);
    RunIngest(c->options, Workspace(c->out));
  });
}

}  // namespace seamap
