#include "seamap/nav/nmea.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "seamap/core/fs.h"
#include "seamap/core/error.h"
#include "seamap/nav/clock.h"

namespace seamap {
namespace {

constexpr size_t kChunk = 1 << 20;
constexpr size_t kMaxWarnings = 20;
constexpr size_t kMaxFields = 32;
constexpr double kKnotsToMps = 1852.0 / 3600.0;
constexpr double kFeetToM = 0.3048;

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// XOR of the characters (the NMEA checksum of what lies between '$' and '*').
unsigned Xor(std::string_view s) {
  unsigned x = 0;
  for (char c : s) x ^= static_cast<unsigned char>(c);
  return x;
}

struct Fields {
  std::array<std::string_view, kMaxFields> f;
  size_t n = 0;
  std::string_view operator[](size_t i) const { return i < n ? f[i] : std::string_view(); }
};

// Parsers of one field: an empty field leaves the value as it is (NaN) and
// succeeds; a malformed one fails.
class FieldParser {
 public:
  FieldParser(const Fields& fields, std::string* why) : fields_(fields), why_(why) {}
  bool ok() const { return ok_; }

  double Number(size_t i) {
    const std::string_view s = fields_[i];
    if (s.empty()) return NAN;
    double v = NAN;
    const char* first = s.data();
    if (*first == '+') ++first;  // from_chars does not take a leading '+' (PASHR writes one)
    const auto [end, ec] = std::from_chars(first, s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size()) return Fail(i, "a number");
    if (!std::isfinite(v)) return Fail(i, "a finite number");  // from_chars reads "nan" and "inf"
    return v;
  }
  int Integer(size_t i) {
    const std::string_view s = fields_[i];
    if (s.empty()) return -1;
    int v = -1;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size()) {
      Fail(i, "an integer");
      return -1;
    }
    return v;
  }
  // hhmmss[.sss] -> seconds since midnight.
  double TimeOfDay(size_t i) {
    const std::string_view s = fields_[i];
    if (s.empty()) return NAN;
    if (s.size() < 6) return Fail(i, "a time hhmmss[.ss]");
    const int h = Digits(s, 0), m = Digits(s, 2);
    double sec = NAN;
    const auto [end, ec] = std::from_chars(s.data() + 4, s.data() + s.size(), sec);
    if (h < 0 || m < 0 || ec != std::errc() || end != s.data() + s.size() || h > 23 || m > 59 || sec >= 61.0) {
      return Fail(i, "a time hhmmss[.ss]");
    }
    return h * 3600.0 + m * 60.0 + sec;
  }
  // ddmm.mmmm (latitude, 2 degree digits) or dddmm.mmmm (longitude) plus N/S or E/W.
  double Angle(size_t i, int degree_digits, char positive, char negative) {
    const std::string_view s = fields_[i], h = fields_[i + 1];
    if (s.empty() && h.empty()) return NAN;
    if (s.size() < static_cast<size_t>(degree_digits) + 2 || h.size() != 1 || (h[0] != positive && h[0] != negative)) {
      return Fail(i, fmt::format("an angle {}mm.mmm and {}/{}", std::string(degree_digits, 'd'), positive, negative));
    }
    int deg = 0;
    for (int k = 0; k < degree_digits; ++k) {
      if (s[k] < '0' || s[k] > '9') return Fail(i, "an angle (degree digits)");
      deg = deg * 10 + (s[k] - '0');
    }
    double minutes = NAN;
    const auto [end, ec] = std::from_chars(s.data() + degree_digits, s.data() + s.size(), minutes);
    if (ec != std::errc() || end != s.data() + s.size() || minutes >= 60.0) return Fail(i, "an angle with minutes below 60");
    const double v = deg + minutes / 60.0;
    return h[0] == negative ? -v : v;
  }
  static int Digits(std::string_view s, size_t at) {
    if (at + 2 > s.size() || s[at] < '0' || s[at] > '9' || s[at + 1] < '0' || s[at + 1] > '9') return -1;
    return (s[at] - '0') * 10 + (s[at + 1] - '0');
  }
  double Fail(size_t i, const std::string& expected) {
    if (ok_) *why_ = fmt::format("field {} '{}' is not {}", i, fields_[i], expected);
    ok_ = false;
    return NAN;
  }

 private:
  const Fields& fields_;
  std::string* why_;
  bool ok_ = true;
};

// Days since 1970 of an RMC ddmmyy date (years 80-99 are 19xx); -1 when invalid.
int64_t RmcDay(std::string_view s) {
  if (s.size() != 6) return -1;
  const int d = FieldParser::Digits(s, 0), m = FieldParser::Digits(s, 2), y = FieldParser::Digits(s, 4);
  if (d < 0 || m < 0 || y < 0) return -1;
  const int year = y < 80 ? 2000 + y : 1900 + y;
  if (!ValidDate(year, m, d)) return -1;
  return DaysFromCivil(year, m, d);
}

}  // namespace

double UtcToUnix(int year, int month, int day, int hour, int minute, double second) {
  if (!ValidDate(year, month, day) || hour < 0 || hour > 23 || minute < 0 || minute > 59 || !(second >= 0) ||
      second >= 61) {
    return NAN;
  }
  return static_cast<double>(DaysFromCivil(year, month, day)) * 86400.0 + hour * 3600.0 + minute * 60.0 + second;
}

const char* NmeaSentenceName(NmeaSentence s) {
  switch (s) {
    case NmeaSentence::kGga: return "GGA";
    case NmeaSentence::kGll: return "GLL";
    case NmeaSentence::kRmc: return "RMC";
    case NmeaSentence::kHdt: return "HDT";
    case NmeaSentence::kZda: return "ZDA";
    case NmeaSentence::kVtg: return "VTG";
    case NmeaSentence::kDpt: return "DPT";
    case NmeaSentence::kDbt: return "DBT";
    case NmeaSentence::kPashr: return "PASHR";
  }
  return "?";
}

bool NmeaChecksumOk(std::string_view line) {
  if (line.size() < 4 || (line[0] != '$' && line[0] != '!')) return false;
  const size_t star = line.size() - 3;
  if (line[star] != '*') return false;
  const int hi = HexDigit(line[star + 1]), lo = HexDigit(line[star + 2]);
  if (hi < 0 || lo < 0) return false;
  return Xor(line.substr(1, star - 1)) == static_cast<unsigned>(hi * 16 + lo);
}

std::string NmeaWithChecksum(std::string_view body) {
  return fmt::format("{}*{:02X}", body, Xor(body.substr(body.empty() ? 0 : 1)));
}

bool ParseNmeaSentence(std::string_view s, NmeaRecord* r, std::string* why) {
  // "$TTSSS,f1,f2,...*HH": split the body between '$' and '*' at commas.
  const size_t star = s.rfind('*');
  const std::string_view body = s.substr(1, (star == std::string_view::npos ? s.size() : star) - 1);
  Fields fields;
  size_t start = 0;
  for (;;) {
    const size_t comma = body.find(',', start);
    if (fields.n == kMaxFields) {
      *why = "too many fields";
      return false;
    }
    fields.f[fields.n++] = body.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  const std::string_view address = fields[0];
  const int64_t line = r->line;
  *r = NmeaRecord();
  r->line = line;
  std::string_view type;
  if (address == "PASHR") {
    r->sentence = NmeaSentence::kPashr;
  } else if (address.size() == 5 && address[0] != 'P') {
    r->talker[0] = address[0];
    r->talker[1] = address[1];
    type = address.substr(2);
  } else {
    *why = "unsupported";
    return false;
  }
  FieldParser p(fields, why);
  if (type.empty()) {
    // $PASHR,hhmmss.sss,heading,T,roll,pitch,heave,roll_sd,pitch_sd,heading_sd,gps_quality,ins_status
    r->time_of_day_s = p.TimeOfDay(1);
    r->heading_deg = p.Number(2);
    r->roll_deg = p.Number(4);
    r->pitch_deg = p.Number(5);
    r->heave_m = p.Number(6);
    r->roll_sigma_deg = p.Number(7);
    r->pitch_sigma_deg = p.Number(8);
    r->heading_sigma_deg = p.Number(9);
  } else if (type == "GGA") {
    r->sentence = NmeaSentence::kGga;
    r->time_of_day_s = p.TimeOfDay(1);
    r->latitude_deg = p.Angle(2, 2, 'N', 'S');
    r->longitude_deg = p.Angle(4, 3, 'E', 'W');
    r->fix_quality = p.Integer(6);
    r->num_satellites = p.Integer(7);
    r->hdop = p.Number(8);
    r->altitude_msl_m = p.Number(9);
    r->geoid_separation_m = p.Number(11);
    r->valid = r->fix_quality > 0;
  } else if (type == "GLL") {
    r->sentence = NmeaSentence::kGll;
    r->latitude_deg = p.Angle(1, 2, 'N', 'S');
    r->longitude_deg = p.Angle(3, 3, 'E', 'W');
    r->time_of_day_s = p.TimeOfDay(5);
    r->valid = fields[6] == "A";
  } else if (type == "RMC") {
    r->sentence = NmeaSentence::kRmc;
    r->time_of_day_s = p.TimeOfDay(1);
    r->valid = fields[2] == "A";
    r->latitude_deg = p.Angle(3, 2, 'N', 'S');
    r->longitude_deg = p.Angle(5, 3, 'E', 'W');
    r->speed_mps = p.Number(7) * kKnotsToMps;
    r->course_deg = p.Number(8);
    if (!fields[9].empty()) {
      const int64_t day = RmcDay(fields[9]);
      if (day < 0) p.Fail(9, "a date ddmmyy");
      else r->date_midnight_s = static_cast<double>(day) * 86400.0;
    }
    const double variation = p.Number(10);
    r->magnetic_variation_deg = fields[11] == "W" ? -variation : variation;
  } else if (type == "HDT") {
    r->sentence = NmeaSentence::kHdt;
    r->heading_deg = p.Number(1);
  } else if (type == "ZDA") {
    r->sentence = NmeaSentence::kZda;
    r->time_of_day_s = p.TimeOfDay(1);
    const int d = p.Integer(2), m = p.Integer(3), y = p.Integer(4);
    if (p.ok() && !fields[2].empty()) {
      if (!ValidDate(y, m, d)) p.Fail(2, "a valid day, month and year");
      else r->date_midnight_s = static_cast<double>(DaysFromCivil(y, m, d)) * 86400.0;
    }
  } else if (type == "VTG") {
    r->sentence = NmeaSentence::kVtg;
    r->course_deg = p.Number(1);
    r->magnetic_course_deg = p.Number(3);
    r->speed_mps = p.Number(5) * kKnotsToMps;
    if (std::isnan(r->speed_mps)) r->speed_mps = p.Number(7) / 3.6;
  } else if (type == "DPT") {
    r->sentence = NmeaSentence::kDpt;
    r->depth_m = p.Number(1);
    r->transducer_offset_m = p.Number(2);
  } else if (type == "DBT") {
    r->sentence = NmeaSentence::kDbt;
    // feet,f,metres,M,fathoms,F: prefer the metre field.
    r->depth_m = p.Number(3);
    if (std::isnan(r->depth_m)) r->depth_m = p.Number(1) * kFeetToM;
  } else {
    *why = "unsupported";
    return false;
  }
  return p.ok();
}

NmeaReader::NmeaReader(const fs::path& path) : path_(path), in_(OpenInput(path, std::ios::binary)) {
  buffer_.resize(kChunk);
}

bool NmeaReader::NextLine(std::string_view* line) {
  for (;;) {
    const char* p = buffer_.data() + begin_;
    const char* nl = static_cast<const char*>(std::memchr(p, '\n', end_ - begin_));
    if (nl != nullptr || (eof_ && end_ > begin_)) {
      const size_t n = nl != nullptr ? static_cast<size_t>(nl - p) : end_ - begin_;
      *line = std::string_view(p, n);
      if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
      begin_ += n + (nl != nullptr ? 1 : 0);
      ++line_;
      return true;
    }
    if (eof_) return false;
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
    if (end_ == buffer_.size()) buffer_.resize(2 * buffer_.size());  // a very long line
    in_.read(buffer_.data() + end_, static_cast<std::streamsize>(buffer_.size() - end_));
    if (in_.bad()) throw IoError(path_.string(), "read failed");
    end_ += static_cast<size_t>(in_.gcount());
    if (in_.eof() || in_.gcount() == 0) eof_ = true;
  }
}

void NmeaReader::Warn(const std::string& what) {
  if (warnings_.size() < kMaxWarnings) warnings_.push_back(fmt::format("{}:{}: {}", path_.string(), line_, what));
}

bool NmeaReader::Next(NmeaRecord* r) {
  std::string_view line;
  std::string why;
  while (NextLine(&line)) {
    if (line.empty() || line[0] == '#' || line[0] == '!') continue;
    if (line[0] != '$') {
      ++num_malformed_;
      Warn("not an NMEA sentence (expected '$')");
      continue;
    }
    if (!NmeaChecksumOk(line)) {
      ++num_bad_checksum_;
      Warn("bad or missing checksum: sentence skipped");
      continue;
    }
    r->line = line_;
    if (!ParseNmeaSentence(line, r, &why)) {
      if (why == "unsupported") {
        ++num_unsupported_;
      } else {
        ++num_malformed_;
        Warn(why + ": sentence skipped");
      }
      continue;
    }
    // Carry the date: ZDA and RMC set it; other timed sentences roll it over at midnight.
    const double tod = r->time_of_day_s;
    const bool dated = !std::isnan(r->date_midnight_s) && !std::isnan(tod);
    if (dated) midnight_s_ = r->date_midnight_s;
    if (!std::isnan(tod)) {
      if (!dated && !std::isnan(midnight_s_) && !std::isnan(last_time_of_day_s_) && tod < last_time_of_day_s_ - 43200.0) {
        midnight_s_ += 86400.0;  // past midnight since the last dated sentence
      }
      last_time_of_day_s_ = tod;
      r->time_s = midnight_s_ + tod;
      last_time_s_ = r->time_s;
    } else {
      r->time_s = last_time_s_;
    }
    ++num_good_;
    return true;
  }
  return false;
}

}  // namespace seamap
