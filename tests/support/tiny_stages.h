// The tiny simulated survey run through the first stages, for the tests of
// the stages after them; ingest with chosen options.
#pragma once

#include <string>

#include "seamap/core/fs.h"
#include "seamap/ingest/ingest.h"

namespace seamap::testing {

// The tiny survey (TinySurvey()) through ingest and then each stage up to
// `last` ("ingest", "odometry", "loops" or "optimize") with default options,
// in FreshDir(name)/out, a folder of the test's own (ctest runs a binary's
// tests in parallel processes); returns that OUT.
fs::path TinyThrough(const std::string& name, const std::string& last);

// Ingests `mission` into OUT with the default options but these;
// `navigation`: auto (the simulator's raw logs) or solution (its nav.csv);
// `strict`: a bad image or navigation record stops ingest (`--strict`).
IngestSummary Ingest(const fs::path& mission, const fs::path& out, bool use_fixes = true,
                     const std::string& navigation = "auto", bool check_images = true, bool strict = false);

}  // namespace seamap::testing
