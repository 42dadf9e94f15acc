// The tiny simulated survey run through the first stages, for the tests of
// the stages after them.
#pragma once

#include <string>

#include "seamap/core/fs.h"

namespace seamap::testing {

// The tiny survey (TinySurvey()) through ingest and then each stage up to
// `last` ("ingest", "odometry", "loops" or "optimize") with default options,
// in FreshDir(name)/out, a folder of the test's own (ctest runs a binary's
// tests in parallel processes); returns that OUT.
fs::path TinyThrough(const std::string& name, const std::string& last);

}  // namespace seamap::testing
