// `seamap nav-decode`: what the PD0 or NMEA parser decoded from a sensor log,
// one CSV row per record, for users debugging their logs.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

namespace seamap {

// No option table: every field is a command-line argument (the log, a
// required format, an output path, a flag), none a tunable with a default.
struct NavDecodeOptions {
  std::string input;          // the log file
  std::string format;         // "pd0" or "nmea"
  std::string output;         // CSV path; empty = standard output
  bool summary_only = false;  // decode and count, write no rows (for benchmarks)

  bool Check(std::string* why) const;
};

struct NavDecodeSummary {
  int64_t num_records = 0;     // decoded
  int64_t num_bad = 0;         // skipped: bad checksum, truncated or malformed
  int64_t num_unsupported = 0; // NMEA sentences of other types
  int64_t bytes = 0;           // size of the input file
  double seconds = 0.0;        // wall time
};

// Decodes `options.input`; rows go to `options.output` (atomically) or to
// `out`. Bad records are skipped with warnings naming the byte offset or line.
// Throws IoError when the input cannot be read.
NavDecodeSummary RunNavDecode(const NavDecodeOptions& options, std::ostream& out);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
void AddNavDecodeCommand(CLI::App* app);
}  // namespace seamap
