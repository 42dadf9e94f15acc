// `seamap report`: the QA report a scientist reads first (OUT/products/
// report.html, one self-contained page with inline SVG plots) and the product
// manifest (OUT/products/manifest.json: every product with CRS, size, checksum).
#pragma once

#include <string>

#include "seamap/formats/workspace.h"

namespace seamap {

class OptionTable;

struct ReportOptions {
  // A reference DEM (GeoTIFF, any CRS; "" for none): the report maps the
  // DEM's difference to it and gives its statistics.
  std::string reference_dem;

  bool Check(std::string* why) const;
  void Bind(OptionTable* table);
};

struct ReportSummary {
  int num_products = 0;
  double wall_time_s = 0.0;
};

// Reads the ingest outputs (and later stages' when present); throws
// IoError/FormatError when the ingest outputs are missing.
ReportSummary RunReport(const ReportOptions& options, const Workspace& workspace);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap report` on the main command line.
void AddReportCommand(CLI::App* app);
}  // namespace seamap
