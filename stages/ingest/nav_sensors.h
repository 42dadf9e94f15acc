// Raw navigation sensor logs (mission.yaml navigation.sensors) turned into
// dead reckoning and fixes: per-sensor time offsets, mountings and lever arms
// applied, bad records, time reversals and gaps reported and counted.
#pragma once

#include <string>
#include <vector>

#include "nav_fusion.h"
#include "seamap/formats/mission.h"
#include "seamap/geo/geodesy.h"
#include "seamap/nav/navigation.h"

namespace seamap::ingest {

// What happened to each log, for the diagnostics.
struct SensorReport {
  std::string file, type, format;
  int64_t records = 0;      // decoded
  int64_t used = 0;         // kept after the checks
  int64_t bad = 0;          // bad checksum, truncated, malformed or invalid measurement
  int64_t backwards = 0;    // time not after the previous record's
  int64_t no_time = 0;      // no UNIX time (NMEA before any date)
  int64_t implausible = 0;  // a value missing or outside its physical range (nav/limits.h)
  int64_t gaps = 0;         // gaps longer than max_gap_s
  double max_gap_s = 0.0;
  // The skipped records that can be named (file:line or file: byte offset)
  // with the reason, the first kMaxListedSkips of them.
  using Skip = SkippedRecord;
  std::vector<Skip> skipped;
  static constexpr size_t kMaxListedSkips = 200;
};

struct RawNavigation {
  DeadReckoning dr;
  std::vector<NavFix> fixes;
  std::vector<SensorReport> sensors;
};

// ingest.max_bad_records applies to logs of at least this many records (a
// fix log may hold a handful, one of them bad).
constexpr int64_t kMinRecordsForTheBadCap = 20;

// The skipped records of one log, into its report: each listed (the first
// kMaxListedSkips) and warned about (the first ten); the damaged ones
// counted, since more than `max_bad` of a log make it wrong rather than
// damaged (ingest.max_bad_records).
class SkipLog {
 public:
  SkipLog(SensorReport* report, double max_bad) : report_(report), max_bad_(max_bad) {}
  // `damage` false: a record that a sound log has too (a DVL dropout).
  void Add(const SkippedRecord& skip, bool damage = true);
  // `n` more damaged records that cannot be named.
  void AddUnnamed(int64_t n) { damaged_ += n; }
  // After the last record: says how many warnings were not shown. InputError
  // naming the first damaged record when more than `max_bad` of the report's
  // records (at least kMinRecordsForTheBadCap) are damaged.
  void Finish() const;

 private:
  static constexpr int kMaxWarnings = 10;
  SensorReport* report_;
  double max_bad_;
  int64_t damaged_ = 0;
  SkippedRecord first_damage_;
  int warnings_ = 0;
};

struct RawNavOptions {
  double max_gap_s = 5.0;            // longer gaps are reported; DR crosses them with extra noise
  double gap_speed_sigma_mps = 0.5;  // 1-sigma of the unknown velocity across a DVL gap
  double fix_sigma_h_m = 1.0;        // default for CSV fixes without sigma (never used when the column exists)
  bool strict = false;               // a bad record stops ingest (ingest.on_bad_record: fail) instead of being skipped
  double max_bad_fraction = 0.1;     // more damaged records than this fraction of a log: an error (ingest.max_bad_records)
};

// Reads every sensor of `mission`. Fatal (InputError naming the file): an
// unreadable log, a log with no usable samples over [t0, t1] (the image
// span), DVL velocities in beam coordinates. Everything else is counted.
RawNavigation LoadRawNavigation(const MissionDescription& mission, const LocalNedFrame& frame,
                                const RawNavOptions& options, double t0, double t1);

// Dead reckoning from a logged DR solution (nav.csv): the increments are its
// position differences; its first sample is the start.
DeadReckoning DeadReckoningFromSolution(const std::vector<NavSample>& samples, double velocity_sigma_mps);

}  // namespace seamap::ingest
