#include "seamap/nav/pd0.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "seamap/core/fs.h"
#include "seamap/core/error.h"
#include "seamap/nav/clock.h"

namespace seamap {
namespace {

constexpr size_t kChunk = 1 << 20;
constexpr size_t kMaxWarnings = 20;
constexpr size_t kHeaderMin = 6;

inline int U8(const uint8_t* p) { return p[0]; }
inline int U16(const uint8_t* p) { return p[0] | (p[1] << 8); }
inline int S16(const uint8_t* p) { return static_cast<int16_t>(static_cast<uint16_t>(U16(p))); }
inline uint32_t U32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}

// Block ids (the first two bytes of each data type).
constexpr int kFixedLeader = 0x0000, kVariableLeader = 0x0080, kVelocity = 0x0100, kCorrelation = 0x0200,
              kEchoIntensity = 0x0300, kPercentGood = 0x0400, kBottomTrack = 0x0600;

void DecodeFixed(const uint8_t* b, size_t n, Pd0FixedLeader* f) {
  // Fields past the block's end are left at zero (short leaders exist, e.g. ExplorerDVL).
  auto u8 = [&](size_t i) { return i < n ? U8(b + i) : 0; };
  auto u16 = [&](size_t i) { return i + 1 < n ? U16(b + i) : 0; };
  auto s16 = [&](size_t i) { return i + 1 < n ? S16(b + i) : 0; };
  f->firmware_version = u8(2);
  f->firmware_revision = u8(3);
  f->system_config = static_cast<uint16_t>(u16(4));
  f->data_flag = u8(6);
  f->lag_length = u8(7);
  f->num_beams = u8(8);
  f->num_cells = u8(9);
  f->pings_per_ensemble = u16(10);
  f->cell_length_cm = u16(12);
  f->blank_after_transmit_cm = u16(14);
  f->signal_processing_mode = u8(16);
  f->low_corr_threshold = u8(17);
  f->num_code_repetitions = u8(18);
  f->percent_good_min = u8(19);
  f->error_velocity_max_mmps = u16(20);
  f->tpp_minutes = u8(22);
  f->tpp_seconds = u8(23);
  f->tpp_hundredths = u8(24);
  f->coordinate_transform = static_cast<uint8_t>(u8(25));
  f->heading_alignment_cdeg = s16(26);
  f->heading_bias_cdeg = s16(28);
  f->sensor_source = static_cast<uint8_t>(u8(30));
  f->sensors_available = static_cast<uint8_t>(u8(31));
  f->bin1_distance_cm = u16(32);
  f->transmit_pulse_length_cm = u16(34);
  f->reference_layer_start = u8(36);
  f->reference_layer_end = u8(37);
  f->false_target_threshold = u8(38);
  f->low_latency_trigger = u8(39);
  f->transmit_lag_distance_cm = u16(40);
  f->system_bandwidth = u16(50);
  f->serial_number = n >= 58 ? U32(b + 54) : 0;
}

void DecodeVariable(const uint8_t* b, size_t n, Pd0VariableLeader* v) {
  auto u8 = [&](size_t i) { return i < n ? U8(b + i) : 0; };
  auto u16 = [&](size_t i) { return i + 1 < n ? U16(b + i) : 0; };
  auto s16 = [&](size_t i) { return i + 1 < n ? S16(b + i) : 0; };
  v->ensemble_number = static_cast<uint32_t>(u16(2)) + (static_cast<uint32_t>(u8(11)) << 16);
  for (int i = 0; i < 7; ++i) v->rtc[i] = u8(4 + i);
  v->bit_result = static_cast<uint16_t>(u16(12));
  v->speed_of_sound_mps = u16(14);
  v->transducer_depth_dm = u16(16);
  v->heading_cdeg = u16(18);
  v->pitch_cdeg = s16(20);
  v->roll_cdeg = s16(22);
  v->salinity_ppt = u16(24);
  v->temperature_cdegc = s16(26);
  v->mpt_minutes = u8(28);
  v->mpt_seconds = u8(29);
  v->mpt_hundredths = u8(30);
  v->heading_stdev_deg = u8(31);
  v->pitch_stdev_ddeg = u8(32);
  v->roll_stdev_ddeg = u8(33);
  for (int i = 0; i < 8; ++i) v->adc[i] = u8(34 + i);
  v->error_status = n >= 46 ? U32(b + 42) : 0;
  v->pressure_dapa = n >= 52 ? static_cast<int32_t>(U32(b + 48)) : 0;
  v->pressure_variance_dapa = n >= 56 ? U32(b + 52) : 0;
  v->has_y2k_clock = n >= 65;
  for (int i = 0; i < 8; ++i) v->y2k_rtc[i] = v->has_y2k_clock ? u8(57 + i) : 0;
}

// A profile block of `cells x 4` values of `width` bytes (2: int16 velocity; 1: uint8).
bool DecodeProfile(const uint8_t* b, size_t n, int cells, int width, Pd0Profile* p, std::string* why) {
  const size_t count = static_cast<size_t>(cells) * 4;
  if (2 + count * width > n) {
    *why = fmt::format("profile block of {} bytes is too short for {} cells", n, cells);
    return false;
  }
  p->present = true;
  p->values.resize(count);
  const uint8_t* d = b + 2;
  if (width == 2) {
    for (size_t i = 0; i < count; ++i) p->values[i] = S16(d + 2 * i);
  } else {
    for (size_t i = 0; i < count; ++i) p->values[i] = d[i];
  }
  return true;
}

bool DecodeBottomTrack(const uint8_t* b, size_t n, Pd0BottomTrack* t, std::string* why) {
  if (n < 44) {
    *why = fmt::format("bottom-track block of {} bytes (at least 44 expected)", n);
    return false;
  }
  t->present = true;
  t->pings_per_ensemble = U16(b + 2);
  for (int i = 0; i < 4; ++i) {
    t->range_cm[i] = static_cast<uint32_t>(U16(b + 16 + 2 * i));
    t->velocity_mmps[i] = S16(b + 24 + 2 * i);
    t->correlation[i] = U8(b + 32 + i);
    t->evaluation_amplitude[i] = U8(b + 36 + i);
    t->percent_good[i] = U8(b + 40 + i);
    t->rssi_amplitude[i] = n >= 76 ? U8(b + 72 + i) : 0;
    if (n >= 81) t->range_cm[i] += static_cast<uint32_t>(U8(b + 77 + i)) << 16;
  }
  t->max_depth_dm = n >= 72 ? U16(b + 70) : 0;
  return true;
}

}  // namespace

const char* Pd0FrameName(Pd0Frame frame) {
  switch (frame) {
    case Pd0Frame::kBeam: return "beam";
    case Pd0Frame::kInstrument: return "instrument";
    case Pd0Frame::kShip: return "ship";
    case Pd0Frame::kEarth: return "earth";
  }
  return "?";
}

int Pd0FixedLeader::FrequencyKhz() const {
  static const int kKhz[8] = {75, 150, 300, 600, 1200, 2400, 0, 0};
  return kKhz[system_config & 0x7];
}

double Pd0Ensemble::TimeS() const {
  const Pd0VariableLeader& v = variable;
  if (v.has_y2k_clock && v.y2k_rtc[0] >= 19 && v.y2k_rtc[0] <= 21) {
    return UtcToUnix(v.y2k_rtc[0] * 100 + v.y2k_rtc[1], v.y2k_rtc[2], v.y2k_rtc[3], v.y2k_rtc[4], v.y2k_rtc[5],
                     v.y2k_rtc[6] + 0.01 * v.y2k_rtc[7]);
  }
  const int year = v.rtc[0] < 80 ? 2000 + v.rtc[0] : 1900 + v.rtc[0];
  return UtcToUnix(year, v.rtc[1], v.rtc[2], v.rtc[3], v.rtc[4], v.rtc[5] + 0.01 * v.rtc[6]);
}

Pd0Reader::Pd0Reader(const fs::path& path) : path_(path), in_(OpenInput(path, std::ios::binary)) {
  buffer_.resize(2 * kChunk);
}

bool Pd0Reader::Fill(size_t need) {
  while (end_ - begin_ < need && !eof_) {
    if (begin_ > 0) {  // keep the unread tail at the front
      std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
      buffer_offset_ += static_cast<int64_t>(begin_);
      end_ -= begin_;
      begin_ = 0;
    }
    if (buffer_.size() < need) buffer_.resize(need + kChunk);
    in_.read(reinterpret_cast<char*>(buffer_.data() + end_), static_cast<std::streamsize>(buffer_.size() - end_));
    const std::streamsize got = in_.gcount();
    if (in_.bad()) throw IoError(path_.string(), "read failed");
    if (got <= 0 || in_.eof()) eof_ = true;
    end_ += static_cast<size_t>(got);
  }
  return end_ - begin_ >= need;
}

void Pd0Reader::Bad(int64_t offset, const std::string& what, size_t skip) {
  ++num_bad_;
  if (warnings_.size() < kMaxWarnings) warnings_.push_back(fmt::format("{}: byte {}: {}", path_.string(), offset, what));
  begin_ += skip;
  bytes_skipped_ += static_cast<int64_t>(skip);
}

bool Pd0Reader::Next(Pd0Ensemble* e) {
  for (;;) {
    // Find the next header id 0x7F 0x7F.
    for (;;) {
      if (!Fill(2)) {
        bytes_skipped_ += static_cast<int64_t>(end_ - begin_);
        begin_ = end_;
        return false;
      }
      const uint8_t* p = buffer_.data() + begin_;
      const uint8_t* q = static_cast<const uint8_t*>(std::memchr(p, 0x7F, end_ - begin_ - 1));
      while (q != nullptr && q[1] != 0x7F) {
        q = static_cast<const uint8_t*>(std::memchr(q + 1, 0x7F, buffer_.data() + end_ - 1 - (q + 1)));
      }
      if (q == nullptr) {
        const size_t skip = end_ - begin_ - 1;  // keep the last byte: it may start a header
        bytes_skipped_ += static_cast<int64_t>(skip);
        begin_ += skip;
        if (eof_) {
          bytes_skipped_ += 1;
          begin_ = end_;
          return false;
        }
        continue;
      }
      const size_t skip = static_cast<size_t>(q - p);
      bytes_skipped_ += static_cast<int64_t>(skip);
      begin_ += skip;
      break;
    }
    const int64_t offset = buffer_offset_ + static_cast<int64_t>(begin_);
    if (!Fill(kHeaderMin)) {
      Bad(offset, "truncated ensemble header at the end of the file", end_ - begin_);
      return false;
    }
    const size_t size = static_cast<size_t>(U16(buffer_.data() + begin_ + 2));
    if (size < kHeaderMin) {
      Bad(offset, fmt::format("ensemble size {} bytes is too small", size), 1);
      continue;
    }
    if (!Fill(size + 2)) {
      Bad(offset, fmt::format("truncated ensemble: {} of {} bytes before the end of the file", end_ - begin_, size + 2),
          end_ - begin_);
      return false;
    }
    const uint8_t* data = buffer_.data() + begin_;
    uint32_t sum = 0;
    for (size_t i = 0; i < size; ++i) sum += data[i];
    const int stored = U16(data + size);
    if ((sum & 0xFFFF) != static_cast<uint32_t>(stored)) {
      Bad(offset, fmt::format("checksum mismatch (computed 0x{:04X}, stored 0x{:04X}): ensemble skipped", sum & 0xFFFF,
                              stored),
          1);
      continue;
    }
    std::string why;
    e->byte_offset = offset;
    if (!Decode(data, size, e, &why)) {
      Bad(offset, why + ": ensemble skipped", 1);
      continue;
    }
    begin_ += size + 2;
    ++num_good_;
    return true;
  }
}

bool Pd0Reader::Decode(const uint8_t* data, size_t size, Pd0Ensemble* e, std::string* why) const {
  const int types = U8(data + 5);
  if (kHeaderMin + 2 * static_cast<size_t>(types) > size || types == 0) {
    *why = fmt::format("{} data types do not fit in an ensemble of {} bytes", types, size);
    return false;
  }
  e->num_data_types = types;
  e->fixed = {};
  e->variable = {};
  e->velocity.present = e->correlation.present = e->echo_intensity.present = e->percent_good.present = false;
  e->bottom_track = {};
  std::vector<size_t> offsets(types);  // small: a handful of types
  for (int i = 0; i < types; ++i) {
    offsets[i] = static_cast<size_t>(U16(data + 6 + 2 * i));
    const size_t lower = i == 0 ? kHeaderMin + 2 * types : offsets[i - 1] + 2;
    if (offsets[i] < lower || offsets[i] + 2 > size) {
      *why = fmt::format("data type {} offset {} is outside the ensemble ({} bytes) or out of order", i + 1, offsets[i],
                         size);
      return false;
    }
  }
  bool have_fixed = false, have_variable = false;
  for (int i = 0; i < types; ++i) {
    const uint8_t* b = data + offsets[i];
    const size_t n = (i + 1 < types ? offsets[i + 1] : size) - offsets[i];
    const int id = U16(b);
    switch (id) {
      case kFixedLeader:
        DecodeFixed(b, n, &e->fixed);
        have_fixed = true;
        if (e->fixed.num_beams != 4) {
          *why = fmt::format("{} beams (4 supported)", e->fixed.num_beams);
          return false;
        }
        break;
      case kVariableLeader:
        DecodeVariable(b, n, &e->variable);
        have_variable = true;
        break;
      case kVelocity:
      case kCorrelation:
      case kEchoIntensity:
      case kPercentGood: {
        if (!have_fixed) {
          *why = "profile data before the fixed leader";
          return false;
        }
        Pd0Profile* p = id == kVelocity ? &e->velocity
                        : id == kCorrelation ? &e->correlation
                        : id == kEchoIntensity ? &e->echo_intensity
                                               : &e->percent_good;
        if (!DecodeProfile(b, n, e->fixed.num_cells, id == kVelocity ? 2 : 1, p, why)) return false;
        break;
      }
      case kBottomTrack:
        if (!DecodeBottomTrack(b, n, &e->bottom_track, why)) return false;
        break;
      default:
        break;  // other data types (status, navigation, ...) are not needed
    }
  }
  if (!have_fixed || !have_variable) {
    *why = "no fixed or variable leader";
    return false;
  }
  return true;
}

}  // namespace seamap

namespace seamap {
namespace {

class ByteWriter {
 public:
  explicit ByteWriter(std::vector<uint8_t>* out) : out_(out) {}
  void U8(int v) { out_->push_back(static_cast<uint8_t>(v & 0xFF)); }
  void U16(int v) {
    U8(v);
    U8(v >> 8);
  }
  void U32(uint32_t v) {
    U16(static_cast<int>(v & 0xFFFF));
    U16(static_cast<int>(v >> 16));
  }
  void PatchU16(size_t at, int v) {
    (*out_)[at] = static_cast<uint8_t>(v & 0xFF);
    (*out_)[at + 1] = static_cast<uint8_t>((v >> 8) & 0xFF);
  }
  size_t size() const { return out_->size(); }

 private:
  std::vector<uint8_t>* out_;
};

}  // namespace

std::vector<uint8_t> EncodePd0Ensemble(const Pd0Ensemble& e) {
  const Pd0FixedLeader& f = e.fixed;
  const Pd0VariableLeader& v = e.variable;
  SEAMAP_CHECK(f.num_beams == 4);
  std::vector<const Pd0Profile*> profiles;
  std::vector<int> profile_ids;
  const Pd0Profile* all[4] = {&e.velocity, &e.correlation, &e.echo_intensity, &e.percent_good};
  for (int i = 0; i < 4; ++i) {
    if (!all[i]->present) continue;
    SEAMAP_CHECK(all[i]->values.size() == static_cast<size_t>(f.num_cells) * 4);
    profiles.push_back(all[i]);
    profile_ids.push_back(kVelocity + 0x100 * i);
  }
  const int types = 2 + static_cast<int>(profiles.size()) + (e.bottom_track.present ? 1 : 0);
  std::vector<uint8_t> out;
  ByteWriter w(&out);
  w.U8(0x7F);
  w.U8(0x7F);
  w.U16(0);  // size, patched below
  w.U8(0);
  w.U8(types);
  const size_t offsets_at = w.size();
  for (int i = 0; i < types; ++i) w.U16(0);
  int type = 0;
  auto begin_block = [&](int id) {
    w.PatchU16(offsets_at + 2 * type++, static_cast<int>(w.size()));
    w.U16(id);
  };
  begin_block(kFixedLeader);
  w.U8(f.firmware_version);
  w.U8(f.firmware_revision);
  w.U16(f.system_config);
  w.U8(f.data_flag);
  w.U8(f.lag_length);
  w.U8(f.num_beams);
  w.U8(f.num_cells);
  w.U16(f.pings_per_ensemble);
  w.U16(f.cell_length_cm);
  w.U16(f.blank_after_transmit_cm);
  w.U8(f.signal_processing_mode);
  w.U8(f.low_corr_threshold);
  w.U8(f.num_code_repetitions);
  w.U8(f.percent_good_min);
  w.U16(f.error_velocity_max_mmps);
  w.U8(f.tpp_minutes);
  w.U8(f.tpp_seconds);
  w.U8(f.tpp_hundredths);
  w.U8(f.coordinate_transform);
  w.U16(f.heading_alignment_cdeg);
  w.U16(f.heading_bias_cdeg);
  w.U8(f.sensor_source);
  w.U8(f.sensors_available);
  w.U16(f.bin1_distance_cm);
  w.U16(f.transmit_pulse_length_cm);
  w.U8(f.reference_layer_start);
  w.U8(f.reference_layer_end);
  w.U8(f.false_target_threshold);
  w.U8(f.low_latency_trigger);
  w.U16(f.transmit_lag_distance_cm);
  for (int i = 0; i < 8; ++i) w.U8(0);  // CPU board serial
  w.U16(f.system_bandwidth);
  w.U8(0);  // system power
  w.U8(0);  // spare
  w.U32(f.serial_number);
  w.U8(0);  // beam angle
  begin_block(kVariableLeader);
  w.U16(static_cast<int>(v.ensemble_number & 0xFFFF));
  for (int i = 0; i < 7; ++i) w.U8(v.rtc[i]);
  w.U8(static_cast<int>(v.ensemble_number >> 16));
  w.U16(v.bit_result);
  w.U16(v.speed_of_sound_mps);
  w.U16(v.transducer_depth_dm);
  w.U16(v.heading_cdeg);
  w.U16(v.pitch_cdeg);
  w.U16(v.roll_cdeg);
  w.U16(v.salinity_ppt);
  w.U16(v.temperature_cdegc);
  w.U8(v.mpt_minutes);
  w.U8(v.mpt_seconds);
  w.U8(v.mpt_hundredths);
  w.U8(v.heading_stdev_deg);
  w.U8(v.pitch_stdev_ddeg);
  w.U8(v.roll_stdev_ddeg);
  for (int i = 0; i < 8; ++i) w.U8(v.adc[i]);
  w.U32(v.error_status);
  w.U16(0);  // spare
  w.U32(static_cast<uint32_t>(v.pressure_dapa));
  w.U32(v.pressure_variance_dapa);
  w.U8(0);  // spare
  for (int i = 0; i < 8; ++i) w.U8(v.has_y2k_clock ? v.y2k_rtc[i] : 0);
  for (size_t k = 0; k < profiles.size(); ++k) {
    begin_block(profile_ids[k]);
    for (int value : profiles[k]->values) {
      if (profile_ids[k] == kVelocity) {
        w.U16(value);
      } else {
        w.U8(value);
      }
    }
  }
  if (e.bottom_track.present) {
    const Pd0BottomTrack& t = e.bottom_track;
    begin_block(kBottomTrack);
    w.U16(t.pings_per_ensemble);
    for (int i = 0; i < 12; ++i) w.U8(0);  // delay, thresholds, mode, error velocity max, reserved
    for (int i = 0; i < 4; ++i) w.U16(static_cast<int>(t.range_cm[i] & 0xFFFF));
    for (int i = 0; i < 4; ++i) w.U16(t.velocity_mmps[i]);
    for (int i = 0; i < 4; ++i) w.U8(t.correlation[i]);
    for (int i = 0; i < 4; ++i) w.U8(t.evaluation_amplitude[i]);
    for (int i = 0; i < 4; ++i) w.U8(t.percent_good[i]);
    for (int i = 0; i < 26; ++i) w.U8(0);  // reference layer
    w.U16(t.max_depth_dm);
    for (int i = 0; i < 4; ++i) w.U8(t.rssi_amplitude[i]);
    w.U8(0);  // gain
    for (int i = 0; i < 4; ++i) w.U8(static_cast<int>(t.range_cm[i] >> 16));
  }
  SEAMAP_CHECK(out.size() < 65536);
  w.PatchU16(2, static_cast<int>(out.size()));
  uint32_t sum = 0;
  for (uint8_t b : out) sum += b;
  w.U16(static_cast<int>(sum & 0xFFFF));
  return out;
}

}  // namespace seamap
