#include "seamap/core/command.h"
#include "seamap/report/report.h"

namespace seamap {

void AddReportCommand(CLI::App* app) {
  auto out = std::make_shared<std::string>();
  CLI::App* sub = app->add_subcommand("report", "Write the QA report (products/report.html) and the product manifest");
  sub->add_option("--out", *out, "Output folder OUT of the run")->required();
  sub->callback([out] { RunReport(ReportOptions{}, Workspace(*out)); });
}

}  // namespace seamap
