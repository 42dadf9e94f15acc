#include "seamap/nav_decode/nav_decode.h"

#include <cmath>
#include <iterator>
#include <memory>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"

namespace seamap {
namespace {

// Appends ",value" (shortest round-trip form), or "," when invalid.
void Put(fmt::memory_buffer* b, double v) {
  b->push_back(',');
  if (std::isfinite(v)) fmt::format_to(std::back_inserter(*b), "{}", v);
}
void PutInt(fmt::memory_buffer* b, int64_t v, bool valid = true) {
  b->push_back(',');
  if (valid) fmt::format_to(std::back_inserter(*b), "{}", v);
}
void PutTime(fmt::memory_buffer* b, double t) {
  if (std::isfinite(t)) fmt::format_to(std::back_inserter(*b), "{:.3f}", t);
}

constexpr const char* kPd0Header =
    "time_s,record,byte_offset,ensemble_number,heading_deg,pitch_deg,roll_deg,depth_m,pressure_dbar,"
    "temperature_degc,salinity_ppt,speed_of_sound_mps,coordinate_frame,num_cells,"
    "bt_velocity_x_mps,bt_velocity_y_mps,bt_velocity_z_mps,bt_velocity_error_mps,"
    "bt_range_beam1_m,bt_range_beam2_m,bt_range_beam3_m,bt_range_beam4_m\n";

void Pd0Row(const Pd0Ensemble& e, fmt::memory_buffer* b) {
  const Pd0VariableLeader& v = e.variable;
  PutTime(b, e.TimeS());
  b->append(std::string_view(e.bottom_track.present ? ",PD0_BT" : ",PD0"));
  PutInt(b, e.byte_offset);
  PutInt(b, v.ensemble_number);
  Put(b, v.heading_cdeg / 100.0);
  Put(b, v.pitch_cdeg / 100.0);
  Put(b, v.roll_cdeg / 100.0);
  Put(b, v.transducer_depth_dm / 10.0);
  Put(b, v.pressure_dapa / 1000.0);
  Put(b, v.temperature_cdegc / 100.0);
  Put(b, v.salinity_ppt);
  Put(b, v.speed_of_sound_mps);
  b->push_back(',');
  b->append(std::string_view(Pd0FrameName(e.fixed.Frame())));
  PutInt(b, e.fixed.num_cells);
  const Pd0BottomTrack& t = e.bottom_track;
  for (int i = 0; i < 4; ++i) {
    const bool ok = t.present && t.velocity_mmps[i] != -32768;
    Put(b, ok ? t.velocity_mmps[i] / 1000.0 : NAN);
  }
  for (int i = 0; i < 4; ++i) Put(b, t.present && t.range_cm[i] > 0 ? t.range_cm[i] / 100.0 : NAN);
  b->push_back('\n');
}

constexpr const char* kNmeaHeader =
    "time_s,record,line,talker,time_of_day_s,valid,latitude_deg,longitude_deg,altitude_msl_m,geoid_separation_m,"
    "fix_quality,num_satellites,hdop,speed_mps,course_deg,magnetic_course_deg,magnetic_variation_deg,heading_deg,"
    "roll_deg,pitch_deg,heave_m,depth_m\n";

void NmeaRow(const NmeaRecord& r, fmt::memory_buffer* b) {
  PutTime(b, r.time_s);
  b->push_back(',');
  b->append(std::string_view(NmeaSentenceName(r.sentence)));
  PutInt(b, r.line);
  b->push_back(',');
  b->append(std::string_view(r.talker));
  Put(b, r.time_of_day_s);
  PutInt(b, r.valid ? 1 : 0);
  Put(b, r.latitude_deg);
  Put(b, r.longitude_deg);
  Put(b, r.altitude_msl_m);
  Put(b, r.geoid_separation_m);
  PutInt(b, r.fix_quality, r.fix_quality >= 0);
  PutInt(b, r.num_satellites, r.num_satellites >= 0);
  Put(b, r.hdop);
  Put(b, r.speed_mps);
  Put(b, r.course_deg);
  Put(b, r.magnetic_course_deg);
  Put(b, r.magnetic_variation_deg);
  Put(b, r.heading_deg);
  Put(b, r.roll_deg);
  Put(b, r.pitch_deg);
  Put(b, r.heave_m);
  Put(b, r.depth_m);
  b->push_back('\n');
}

void LogWarnings(const std::vector<std::string>& warnings, int64_t count) {
  for (const std::string& w : warnings) spdlog::warn("{}", w);
  if (count > static_cast<int64_t>(warnings.size())) {
    spdlog::warn("... and {} more", count - static_cast<int64_t>(warnings.size()));
  }
}

}  // namespace

bool NavDecodeOptions::Check(std::string* why) const {
  if (input.empty()) {
    *why = "FILE is required";
    return false;
  }
  if (format != "pd0" && format != "nmea") {
    *why = "--format must be pd0 or nmea, not '" + format + "'";
    return false;
  }
  return true;
}

NavDecodeSummary RunNavDecode(const NavDecodeOptions& options, std::ostream& out) {
  Timer timer;
  NavDecodeSummary summary;
  std::error_code ec;
  summary.bytes = static_cast<int64_t>(fs::file_size(options.input, ec));
  std::unique_ptr<AtomicFile> file;
  if (!options.output.empty() && !options.summary_only) file = std::make_unique<AtomicFile>(options.output);
  std::ostream& sink = file ? static_cast<std::ostream&>(file->stream()) : out;
  fmt::memory_buffer buffer;
  auto flush = [&](bool force) {
    if (buffer.size() > (1 << 16) || (force && buffer.size() > 0)) {
      sink.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      buffer.clear();
    }
  };
  const bool rows = !options.summary_only;
  if (options.format == "pd0") {
    Pd0Reader reader(options.input);
    Pd0Ensemble e;
    if (rows) buffer.append(std::string_view(kPd0Header));
    while (reader.Next(&e)) {
      ++summary.num_records;
      if (rows) {
        Pd0Row(e, &buffer);
        flush(false);
      }
    }
    summary.num_bad = reader.num_bad();
    LogWarnings(reader.warnings(), reader.num_bad());
  } else {
    NmeaReader reader(options.input);
    NmeaRecord r;
    if (rows) buffer.append(std::string_view(kNmeaHeader));
    while (reader.Next(&r)) {
      ++summary.num_records;
      if (rows) {
        NmeaRow(r, &buffer);
        flush(false);
      }
    }
    summary.num_bad = reader.num_bad_checksum() + reader.num_malformed();
    summary.num_unsupported = reader.num_unsupported();
    LogWarnings(reader.warnings(), summary.num_bad);
  }
  flush(true);
  if (file) {
    file->Commit();
  } else if (rows) {
    out.flush();
    if (!out) throw IoError("<standard output>", "write failed");
  }
  summary.seconds = timer.ElapsedSeconds();
  return summary;
}

}  // namespace seamap
