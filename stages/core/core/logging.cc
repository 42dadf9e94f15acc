#include "seamap/core/logging.h"

#include "seamap/core/stage.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace seamap {

void InitLogging(int verbosity, bool quiet) {
  static auto logger = [] {
    auto l = spdlog::stderr_color_mt("seamap");
    l->set_pattern("%^[%H:%M:%S %L]%$ %v");
    return l;
  }();
  spdlog::set_default_logger(logger);
  spdlog::level::level_enum level = spdlog::level::info;
  if (quiet) level = spdlog::level::warn;
  if (verbosity == 1) level = spdlog::level::debug;
  if (verbosity >= 2) level = spdlog::level::trace;
  spdlog::set_level(level);
}

void LogStageHeading(const std::string& heading) { spdlog::info("== {} ==", heading); }

}  // namespace seamap
