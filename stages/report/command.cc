#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/core/options.h"
#include "seamap/report/report.h"

namespace seamap {

void AddReportCommand(CLI::App* app) {
  struct Args {
    ReportOptions options;
    std::string out;
    std::unique_ptr<TableFlags> flags;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app->add_subcommand("report", "Write the QA report (products/report.html) and the product manifest");
  sub->add_option("--out", a->out, "Output folder OUT of the run")->required();
  a->flags = std::make_unique<TableFlags>(sub, ReportOptions::Table().Bind(&a->options));
  sub->callback([a] {
    a->flags->Apply();
    CheckOptionsOrThrow(a->options);
    RunReport(a->options, Workspace(a->out));
  });
}

}  // namespace seamap
