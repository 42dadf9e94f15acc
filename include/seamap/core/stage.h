// How every stage's run begins.
#pragma once

#include <string>

#include "seamap/core/options.h"
#include "seamap/core/timer.h"

namespace seamap {

// A heading line for a stage ("== ingest ==").
void LogStageHeading(const std::string& heading);

// The start of a stage's run: its options checked (OptionError: exit code 2),
// its heading logged; returns the timer of the run.
template <typename Options>
Timer StartStage(const std::string& heading, const Options& options) {
  CheckOptionsOrThrow(options);
  LogStageHeading(heading);
  return Timer();
}

}  // namespace seamap
