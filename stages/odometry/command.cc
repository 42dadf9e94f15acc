#include "seamap/core/command.h"
#include "seamap/odometry/odometry.h"

namespace seamap {
namespace {
struct OdometryCommand {
  OdometryOptions options;
  std::string out;
  std::unique_ptr<TableFlags> flags;
};
}  // namespace

void AddOdometryCommand(CLI::App* app) {
  auto c = std::make_shared<OdometryCommand>();
  CLI::App* sub = app->add_subcommand(
      "odometry", "Stereo visual odometry between consecutive pairs (after ingest): edges with covariance, tracks");
  sub->add_option("--out", c->out, "Output folder OUT of seamap ingest (writes OUT/work/odometry)")->required();
  c->flags = std::make_unique<TableFlags>(sub, OdometryOptions::Table().Bind(&c->options));
  sub->callback([c] {
    c->flags->Apply();
    CheckOptionsOrThrow(c->options);
    RunOdometry(c->options, Workspace(c->out));
  });
}

}  // namespace seamap
