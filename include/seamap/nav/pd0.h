// Teledyne RDI PD0 binary ensembles (DVL/ADCP output): a streaming reader that
// verifies each ensemble's checksum and decodes the fixed and variable leaders,
// the profile blocks and bottom track. Field names follow RDI's "PD0 output
// format" manual; raw integers keep their unit in the name (cm, mm/s, 0.01 deg).
#pragma once

#include <array>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "seamap/core/fs.h"

namespace seamap {

// Frame of the velocities, from bits 4-3 of the coordinate-transform byte.
enum class Pd0Frame { kBeam = 0, kInstrument = 1, kShip = 2, kEarth = 3 };
const char* Pd0FrameName(Pd0Frame frame);  // "beam", "instrument", "ship", "earth"

struct Pd0FixedLeader {
  int firmware_version = 0, firmware_revision = 0;
  uint16_t system_config = 0;  // frequency, beam pattern, orientation, ... (see accessors)
  int data_flag = 0;           // 0 real, 1 simulated
  int lag_length = 0, num_beams = 0, num_cells = 0;
  int pings_per_ensemble = 0;
  int cell_length_cm = 0, blank_after_transmit_cm = 0;
  int signal_processing_mode = 0, low_corr_threshold = 0, num_code_repetitions = 0, percent_good_min = 0;
  int error_velocity_max_mmps = 0;
  int tpp_minutes = 0, tpp_seconds = 0, tpp_hundredths = 0;
  uint8_t coordinate_transform = 0;
  int heading_alignment_cdeg = 0, heading_bias_cdeg = 0;
  uint8_t sensor_source = 0, sensors_available = 0;
  int bin1_distance_cm = 0, transmit_pulse_length_cm = 0;
  int reference_layer_start = 0, reference_layer_end = 0;  // cells
  int false_target_threshold = 0, low_latency_trigger = 0;
  int transmit_lag_distance_cm = 0;
  int system_bandwidth = 0;
  uint32_t serial_number = 0;  // 0 when the leader is too short to hold it

  int FrequencyKhz() const;    // 75 .. 2400; 0 when the code is unknown
  int BeamAngleCode() const { return (system_config >> 8) & 0x3; }      // 0: 15, 1: 20, 2: 30 deg, 3: other
  int BeamConfigCode() const { return (system_config >> 12) & 0xF; }    // 4: 4-beam Janus
  bool UpwardLooking() const { return (system_config >> 7) & 1; }
  Pd0Frame Frame() const { return static_cast<Pd0Frame>((coordinate_transform >> 3) & 0x3); }
  bool TiltsUsed() const { return (coordinate_transform >> 2) & 1; }
  bool ThreeBeamAllowed() const { return (coordinate_transform >> 1) & 1; }
  bool BinMapping() const { return coordinate_transform & 1; }
};

struct Pd0VariableLeader {
  uint32_t ensemble_number = 0;          // with the MSB byte (ensemble roll-over count)
  std::array<int, 7> rtc{};              // year (2 digits), month, day, hour, minute, second, hundredths
  uint16_t bit_result = 0;
  int speed_of_sound_mps = 0;
  int transducer_depth_dm = 0;           // decimetres
  int heading_cdeg = 0, pitch_cdeg = 0, roll_cdeg = 0;  // 0.01 deg
  int salinity_ppt = 0;
  int temperature_cdegc = 0;             // 0.01 deg C
  int mpt_minutes = 0, mpt_seconds = 0, mpt_hundredths = 0;
  int heading_stdev_deg = 0, pitch_stdev_ddeg = 0, roll_stdev_ddeg = 0;  // 1 and 0.1 deg
  std::array<int, 8> adc{};
  uint32_t error_status = 0;             // bytes 42-45, little-endian
  int32_t pressure_dapa = 0;             // decapascal (signed: a sensor near the surface may read below zero)
  uint32_t pressure_variance_dapa = 0;
  bool has_y2k_clock = false;
  std::array<int, 8> y2k_rtc{};          // century, year, month, day, hour, minute, second, hundredths
};

// One profile block: `cells x beams` values, cell-major.
struct Pd0Profile {
  bool present = false;
  std::vector<int> values;
  int At(int cell, int beam) const { return values[static_cast<size_t>(cell) * 4 + beam]; }
};

struct Pd0BottomTrack {
  bool present = false;
  int pings_per_ensemble = 0;
  std::array<uint32_t, 4> range_cm{};     // per beam, 0 = no detection (MSB bytes included when sent)
  std::array<int, 4> velocity_mmps{};     // per beam or frame axis; -32768 = invalid
  std::array<int, 4> correlation{}, evaluation_amplitude{}, percent_good{}, rssi_amplitude{};
  int max_depth_dm = 0;
};

struct Pd0Ensemble {
  int64_t byte_offset = 0;  // of the header in the file
  int num_data_types = 0;
  Pd0FixedLeader fixed;
  Pd0VariableLeader variable;
  Pd0Profile velocity, correlation, echo_intensity, percent_good;  // velocity in mm/s
  Pd0BottomTrack bottom_track;

  // UNIX time from the Y2K clock when present, else from the 2-digit RTC
  // (years < 80 are 20xx); NaN when the clock fields are not a valid date.
  double TimeS() const;
};

// Encodes an ensemble as PD0 bytes: header, fixed leader (59 bytes), variable
// leader (65 bytes, with the Y2K clock), the profile blocks that are present
// and bottom track (81 bytes) when present, then the checksum. For the
// simulator's DVL logs and for tests; the inverse of Pd0Reader's decoding.
std::vector<uint8_t> EncodePd0Ensemble(const Pd0Ensemble& ensemble);

// Streams the ensembles of a PD0 file. Each ensemble must start with 0x7F7F,
// hold consistent offsets and match its checksum (sum of the bytes, mod 65536);
// a bad one is skipped (with a warning naming the byte offset, counted) and
// the reader resynchronises at the next header. Throws IoError when the file
// cannot be opened or read.
class Pd0Reader {
 public:
  explicit Pd0Reader(const fs::path& path);
  // Decodes the next good ensemble into `ensemble` (storage reused); false at end.
  bool Next(Pd0Ensemble* ensemble);

  int64_t num_good() const { return num_good_; }
  int64_t num_bad() const { return num_bad_; }
  int64_t bytes_skipped() const { return bytes_skipped_; }
  // The first few problems, "FILE: byte N: what" (all are counted).
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  bool Fill(size_t need);
  void Bad(int64_t offset, const std::string& what, size_t skip);
  bool Decode(const uint8_t* data, size_t size, Pd0Ensemble* e, std::string* why) const;

  fs::path path_;
  std::ifstream in_;
  std::vector<uint8_t> buffer_;
  size_t begin_ = 0, end_ = 0;  // valid bytes in buffer_
  int64_t buffer_offset_ = 0;   // file offset of buffer_[0]
  bool eof_ = false;
  int64_t num_good_ = 0, num_bad_ = 0, bytes_skipped_ = 0;
  std::vector<std::string> warnings_;
};

}  // namespace seamap
