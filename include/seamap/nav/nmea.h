// NMEA 0183 sentences from GNSS receivers, compasses, INS and sounders: a
// streaming line reader that verifies each checksum and decodes GGA, GLL, RMC,
// HDT, ZDA, VTG, DPT, DBT and PASHR from any talker, carrying the date from the
// latest ZDA or RMC to the time of every later sentence.
#pragma once

#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "seamap/core/fs.h"

namespace seamap {

enum class NmeaSentence { kGga, kGll, kRmc, kHdt, kZda, kVtg, kDpt, kDbt, kPashr };
const char* NmeaSentenceName(NmeaSentence s);  // "GGA", ..., "PASHR"

// One decoded sentence. Every field is NaN (or -1) when the sentence does not
// carry it or leaves it empty.
struct NmeaRecord {
  long line = 0;                 // 1-based line in the file
  NmeaSentence sentence = NmeaSentence::kGga;
  char talker[3] = {0, 0, 0};    // "GP", "IN", "HE", ...; empty for proprietary sentences
  double time_of_day_s = NAN;    // UTC seconds since midnight, from the sentence
  double date_midnight_s = NAN;  // UNIX time of the UTC midnight of the sentence's own date (ZDA, RMC)
  // UNIX time: the sentence's time of day on the carried date; a sentence
  // without its own time (HDT, VTG, DPT, DBT) takes the latest timed one's.
  // NaN until a ZDA or RMC has given the date.
  double time_s = NAN;
  bool valid = true;             // RMC/GLL status 'A', GGA quality > 0; false when the device says invalid
  double latitude_deg = NAN, longitude_deg = NAN;
  double altitude_msl_m = NAN, geoid_separation_m = NAN;  // GGA
  int fix_quality = -1, num_satellites = -1;              // GGA
  double hdop = NAN;
  double speed_mps = NAN, course_deg = NAN, magnetic_course_deg = NAN, magnetic_variation_deg = NAN;  // RMC, VTG
  double heading_deg = NAN;                               // HDT, PASHR (true)
  double roll_deg = NAN, pitch_deg = NAN, heave_m = NAN;  // PASHR
  double roll_sigma_deg = NAN, pitch_sigma_deg = NAN, heading_sigma_deg = NAN;  // PASHR
  double depth_m = NAN;            // DPT, DBT: water depth below the transducer
  double transducer_offset_m = NAN;  // DPT
};

// Decodes one sentence (without the line terminator) whose checksum is known to
// be right. Returns false with `why` for an unsupported sentence ("unsupported")
// or a malformed field. Does not carry dates: `time_s` stays NaN.
bool ParseNmeaSentence(std::string_view sentence, NmeaRecord* record, std::string* why);

// True when `line` is "$...*HH" with HH the XOR of the characters between.
bool NmeaChecksumOk(std::string_view line);
// `body` ("$...", no '*') with its checksum appended: "$...*HH" (for writers).
std::string NmeaWithChecksum(std::string_view body);

// Streams a log. Blank lines, '#' comments and AIS ('!') lines are ignored;
// unsupported sentences are counted; bad checksums and malformed sentences are
// skipped with a warning naming the line (the first few kept) and counted.
// Throws IoError when the file cannot be opened or read.
class NmeaReader {
 public:
  explicit NmeaReader(const fs::path& path);
  bool Next(NmeaRecord* record);

  int64_t num_good() const { return num_good_; }
  int64_t num_bad_checksum() const { return num_bad_checksum_; }
  int64_t num_malformed() const { return num_malformed_; }
  int64_t num_unsupported() const { return num_unsupported_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  bool NextLine(std::string_view* line);
  void Warn(const std::string& what);

  fs::path path_;
  std::ifstream in_;
  std::vector<char> buffer_;
  size_t begin_ = 0, end_ = 0;
  bool eof_ = false;
  long line_ = 0;
  // Date carried from ZDA/RMC: UNIX time of the current UTC midnight.
  double midnight_s_ = NAN;
  double last_time_of_day_s_ = NAN;
  double last_time_s_ = NAN;
  int64_t num_good_ = 0, num_bad_checksum_ = 0, num_malformed_ = 0, num_unsupported_ = 0;
  std::vector<std::string> warnings_;
};

}  // namespace seamap
