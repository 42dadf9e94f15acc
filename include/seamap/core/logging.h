// Logging through spdlog: milestones at info, detail at debug (-v) and trace (-vv).
#pragma once

#include <spdlog/spdlog.h>

namespace seamap {

// Sets the process-wide log level: 0 = info, 1 = debug, 2+ = trace; quiet = warnings only.
void InitLogging(int verbosity, bool quiet = false);

}  // namespace seamap
