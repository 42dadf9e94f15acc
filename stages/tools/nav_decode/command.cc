#include <iostream>

#include <fmt/format.h>

#include "seamap/core/command.h"
#include "seamap/core/logging.h"
#include "seamap/nav_decode/nav_decode.h"

namespace seamap {

void AddNavDecodeCommand(CLI::App* app) {
  auto options = std::make_shared<NavDecodeOptions>();
  CLI::App* sub = app->add_subcommand("nav-decode", "Print what the PD0 or NMEA parser decodes from a log, as CSV");
  // No option table: none of the arguments is a tunable with a default (NavDecodeOptions).
  // A positional argument: a plain option.
  sub->add_option("FILE", options->input, "The log: RDI PD0 binary or NMEA 0183 text")->required();
  // Required, without a default a row could give: a plain option (NavDecodeOptions::Check names the choices).
  sub->add_option("--format", options->format, "pd0 or nmea")->required();
  // A path, empty meaning standard output: a plain option.
  sub->add_option("--output", options->output, "Write the CSV here instead of standard output");
  // A flag that takes no value: a plain option.
  sub->add_flag("--summary", options->summary_only, "Only count the records and print the decoding rate");
  sub->callback([options] {
    CheckOptionsOrThrow(*options);
    const NavDecodeSummary s = RunNavDecode(*options, std::cout);
    const std::string line =
        fmt::format("{}: {} records decoded, {} bad, {} unsupported; {:.3f} s, {:.0f} records/s, {:.1f} MB/s",
                    options->input, s.num_records, s.num_bad, s.num_unsupported, s.seconds,
                    s.num_records / std::max(s.seconds, 1e-9), s.bytes / 1e6 / std::max(s.seconds, 1e-9));
    if (options->summary_only) {
      std::cout << line << std::endl;
    } else {
      spdlog::info("{}", line);
    }
  });
}

}  // namespace seamap
