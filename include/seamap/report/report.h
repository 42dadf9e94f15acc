// `seamap report`: the QA report a scientist reads first (OUT/products/
// report.html, one self-contained page with inline SVG plots) and the product
// manifest (OUT/products/manifest.json: every product with CRS, size, checksum).
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/formats/workspace.h"

namespace seamap {

// Options: the table in stages/report/report.cc (`seamap report --help`, configs/default.yaml).
struct ReportOptions {
  std::string reference_dem;

  ReportOptions();
  bool Check(std::string* why) const;
  static const OptionTable& Table();
};

struct ReportSummary {
  int num_products = 0;
  double wall_time_s = 0.0;
};

// Reads the ingest outputs (and later stages' when present); throws
// IoError/FormatError when the ingest outputs are missing.
ReportSummary RunReport(const ReportOptions& options, const Workspace& workspace);

}  // namespace seamap
