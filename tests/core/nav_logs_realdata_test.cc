// The PD0 and NMEA parsers on real device logs (label realdata), against the
// expected values shipped with them: OOI's decoded particles (.yml) for the
// ExplorerDVL file and gpsd's regression JSON (.chk) for the NMEA logs.
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"
#include "support/test_support.h"

namespace seamap {
namespace {

fs::path NavLog(const std::string& relative) {
  const fs::path p = testing::DataDir() / "nav_logs" / relative;
  if (!fs::exists(p)) ADD_FAILURE() << "real data missing: " << p << " (set SEAMAP_DATA)";
  return p;
}

std::vector<Pd0Ensemble> ReadPd0(const fs::path& path, int64_t* bad = nullptr) {
  Pd0Reader reader(path);
  std::vector<Pd0Ensemble> out;
  Pd0Ensemble e;
  while (reader.Next(&e)) out.push_back(e);
  if (bad != nullptr) *bad = reader.num_bad();
  return out;
}

std::vector<int> Column(const Pd0Profile& p, int beam) {
  std::vector<int> out;
  for (size_t c = 0; c < p.values.size() / 4; ++c) out.push_back(p.At(static_cast<int>(c), beam));
  return out;
}

// Every field of every OOI particle: the leaders, the error-status bits and the profiles.
TEST(Pd0RealData, ExplorerDvlMatchesEveryExpectedField) {
  const std::vector<Pd0Ensemble> ensembles = ReadPd0(NavLog("rdi_pd0/LA101636_20.PD0"));
  const YAML::Node expected = YAML::LoadFile(NavLog("rdi_pd0/LA101636_20.yml").string())["data"];
  ASSERT_EQ(ensembles.size(), expected.size());
  int checked = 0;
  for (size_t i = 0; i < ensembles.size(); ++i) {
    const Pd0Ensemble& e = ensembles[i];
    const Pd0FixedLeader& f = e.fixed;
    const Pd0VariableLeader& v = e.variable;
    const YAML::Node y = expected[i];
    SCOPED_TRACE("ensemble " + std::to_string(i + 1));
    std::map<std::string, double> ours = {
        {"firmware_version", f.firmware_version},
        {"firmware_revision", f.firmware_revision},
        {"sysconfig_frequency", f.FrequencyKhz()},
        {"sysconfig_beam_pattern", (f.system_config >> 3) & 1},
        {"sysconfig_sensor_config", (f.system_config >> 4) & 3},
        {"sysconfig_head_attached", (f.system_config >> 6) & 1},
        {"sysconfig_vertical_orientation", f.UpwardLooking()},
        {"sysconfig_beam_angle", f.BeamAngleCode()},
        {"sysconfig_beam_config", f.BeamConfigCode()},
        {"data_flag", f.data_flag},
        {"lag_length", f.lag_length},
        {"num_beams", f.num_beams},
        {"num_cells", f.num_cells},
        {"pings_per_ensemble", f.pings_per_ensemble},
        {"cell_length", f.cell_length_cm},
        {"blank_after_transmit", f.blank_after_transmit_cm},
        {"signal_processing_mode", f.signal_processing_mode},
        {"low_corr_threshold", f.low_corr_threshold},
        {"num_code_repetitions", f.num_code_repetitions},
        {"percent_good_min", f.percent_good_min},
        {"error_vel_threshold", f.error_velocity_max_mmps},
        {"time_per_ping_minutes", f.tpp_minutes},
        {"time_per_ping_seconds", f.tpp_seconds + 0.01 * f.tpp_hundredths},
        {"coord_transform_type", static_cast<int>(f.Frame())},
        {"coord_transform_tilts", f.TiltsUsed()},
        {"coord_transform_beams", f.ThreeBeamAllowed()},
        {"coord_transform_mapping", f.BinMapping()},
        {"heading_alignment", f.heading_alignment_cdeg},
        {"heading_bias", f.heading_bias_cdeg},
        {"bin_1_distance", f.bin1_distance_cm},
        {"transmit_pulse_length", f.transmit_pulse_length_cm},
        {"reference_layer_start", f.reference_layer_start},
        {"reference_layer_stop", f.reference_layer_end},
        {"false_target_threshold", f.false_target_threshold},
        {"low_latency_trigger", f.low_latency_trigger},
        {"transmit_lag_distance", f.transmit_lag_distance_cm},
        {"system_bandwidth", f.system_bandwidth},
        {"serial_number", f.serial_number},
        {"ensemble_number", v.ensemble_number & 0xFFFF},
        {"ensemble_number_increment", v.ensemble_number >> 16},
        {"bit_result_demod_1", (v.bit_result >> 3) & 1},
        {"bit_result_demod_0", (v.bit_result >> 4) & 1},
        {"bit_result_timing", (v.bit_result >> 1) & 1},
        {"speed_of_sound", v.speed_of_sound_mps},
        {"transducer_depth", v.transducer_depth_dm},
        {"heading", v.heading_cdeg},
        {"pitch", v.pitch_cdeg},
        {"roll", v.roll_cdeg},
        {"salinity", v.salinity_ppt},
        {"temperature", v.temperature_cdegc},
        {"mpt_minutes", v.mpt_minutes},
        {"mpt_seconds", v.mpt_seconds + 0.01 * v.mpt_hundredths},
        {"heading_stdev", v.heading_stdev_deg},
        {"pitch_stdev", v.pitch_stdev_ddeg},
        {"roll_stdev", v.roll_stdev_ddeg},
        {"pressure", v.pressure_dapa},
        {"pressure_variance", v.pressure_variance_dapa},
        // Seconds since 1900 (NTP), as OOI timestamps are.
        {"internal_timestamp", e.TimeS() + 2208988800.0},
        {"ensemble_start_time", e.TimeS() + 2208988800.0},
    };
    const char* sources[] = {"temperature", "conductivity", "roll", "pitch", "heading", "depth", "speed"};
    for (int bit = 0; bit < 7; ++bit) {
      ours[std::string("sensor_source_") + sources[bit]] = (f.sensor_source >> bit) & 1;
      ours[std::string("sensor_available_") + sources[bit]] = (f.sensors_available >> bit) & 1;
    }
    const char* adc[] = {"transmit_current", "transmit_voltage", "ambient_temp", "pressure_plus",
                         "pressure_minus", "attitude_temp", "attitude", "contamination_sensor"};
    for (int k = 0; k < 8; ++k) ours[std::string("adc_") + adc[k]] = v.adc[k];
    // Error status word, bytes 42..45 (RDI manual, "Error Status Word").
    const std::vector<std::pair<const char*, int>> status = {
        {"bus_error_exception", 0}, {"address_error_exception", 1}, {"illegal_instruction_exception", 2},
        {"zero_divide_instruction", 3}, {"emulator_exception", 4}, {"unassigned_exception", 5},
        {"watchdog_restart_occurred", 6}, {"battery_saver_power", 7}, {"pinging", 8},
        {"cold_wakeup_occurred", 14}, {"unknown_wakeup_occurred", 15}, {"clock_read_error", 16},
        {"unexpected_alarm", 17}, {"clock_jump_forward", 18}, {"clock_jump_backward", 19}, {"power_fail", 27},
        {"spurious_dsp_interrupt", 28}, {"spurious_uart_interrupt", 29}, {"spurious_clock_interrupt", 30},
        {"level_7_interrupt", 31}};
    for (const auto& [name, bit] : status) ours[name] = (v.error_status >> bit) & 1;
    for (const auto& [key, value] : ours) {
      ASSERT_TRUE(y[key]) << "fixture lacks " << key;
      EXPECT_NEAR(value, y[key].as<double>(), key.find("time") != std::string::npos ? 1e-6 : 1e-9) << key;
      ++checked;
    }
    std::vector<int> rtc(v.rtc.begin(), v.rtc.end());
    EXPECT_EQ(rtc, y["real_time_clock"].as<std::vector<int>>());
    // Earth coordinates: beams 1-4 are east, north, up, error.
    EXPECT_EQ(Column(e.velocity, 0), y["water_velocity_east"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.velocity, 1), y["water_velocity_north"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.velocity, 2), y["water_velocity_up"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.velocity, 3), y["error_velocity"].as<std::vector<int>>());
    for (int b = 0; b < 4; ++b) {
      const std::string n = std::to_string(b + 1);
      EXPECT_EQ(Column(e.correlation, b), y["correlation_magnitude_beam" + n].as<std::vector<int>>());
      EXPECT_EQ(Column(e.echo_intensity, b), y["echo_intensity_beam" + n].as<std::vector<int>>());
    }
    EXPECT_EQ(Column(e.percent_good, 0), y["percent_good_3beam"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.percent_good, 1), y["percent_transforms_reject"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.percent_good, 2), y["percent_bad_beams"].as<std::vector<int>>());
    EXPECT_EQ(Column(e.percent_good, 3), y["percent_good_4beam"].as<std::vector<int>>());
    checked += 17;
  }
  // Every particle field but the three bookkeeping keys (_index, particle_object, particle_type).
  EXPECT_EQ(checked, static_cast<int>(ensembles.size()) * (static_cast<int>(expected[0].size()) - 3));
}

TEST(Pd0RealData, GliderDvlBottomTrack) {
  int64_t bad = -1;
  const std::vector<Pd0Ensemble> ensembles = ReadPd0(NavLog("rdi_pd0/LA100204.PD0"), &bad);
  ASSERT_EQ(ensembles.size(), 107u);
  EXPECT_EQ(bad, 0);
  int with_bt = 0, four_beam = 0;
  for (const Pd0Ensemble& e : ensembles) {
    EXPECT_EQ(e.fixed.Frame(), Pd0Frame::kEarth);
    if (!e.bottom_track.present) continue;
    ++with_bt;
    bool all = true;
    for (int v : e.bottom_track.velocity_mmps) all = all && v != -32768;
    four_beam += all;
  }
  EXPECT_EQ(with_bt, 52);
  EXPECT_EQ(four_beam, 49);
  // 2012-01-10 02:04:20 to 02:08:46 UTC; the glider ends 18-20 m above the bottom.
  EXPECT_NEAR(ensembles.front().TimeS(), 1326161060.37, 1e-6);
  EXPECT_LT(ensembles.back().TimeS(), 1326161060.37 + 267);
  const Pd0BottomTrack& last = ensembles.back().bottom_track;
  ASSERT_TRUE(last.present);
  for (uint32_t r : last.range_cm) {
    EXPECT_GE(r, 1800u);
    EXPECT_LE(r, 2000u);
  }
}

TEST(Pd0RealData, AdcpSampleInBeamCoordinates) {
  const std::vector<Pd0Ensemble> ensembles = ReadPd0(NavLog("rdi_pd0/adp_rdi.000"));
  ASSERT_EQ(ensembles.size(), 9u);
  EXPECT_EQ(ensembles[0].fixed.Frame(), Pd0Frame::kBeam);
  EXPECT_EQ(ensembles[0].fixed.num_cells, 84);
  EXPECT_NEAR(ensembles[0].variable.heading_cdeg / 100.0, 278.14, 1e-9);
  EXPECT_EQ(ensembles[0].variable.salinity_ppt, 35);
}

// gpsd's JSON after each sentence line of a .chk file: the fields that sentence carries must agree.
void CompareWithGpsd(const std::string& log, double time_shift_s) {
  const fs::path path = NavLog("nmea_0183/" + log);
  NmeaReader reader(path);
  std::map<long, NmeaRecord> by_line;
  NmeaRecord r;
  while (reader.Next(&r)) by_line[r.line] = r;
  EXPECT_EQ(reader.num_bad_checksum() + reader.num_malformed(), 0);
  // The .chk repeats the log's sentence lines, each followed by gpsd's reports.
  std::vector<std::string> sentences;
  {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) sentences.push_back(line);
  }
  std::ifstream chk(path.string() + ".chk");
  ASSERT_TRUE(chk) << path << ".chk";
  std::string line;
  size_t cursor = 0;
  long current = 0;
  int compared = 0;
  while (std::getline(chk, line)) {
    if (line.empty()) continue;
    if (line[0] != '{') {
      while (cursor < sentences.size() && sentences[cursor] != line) ++cursor;
      ASSERT_LT(cursor, sentences.size()) << "chk line not in the log: " << line;
      current = static_cast<long>(++cursor);
      continue;
    }
    const auto it = by_line.find(current);
    if (it == by_line.end()) continue;  // a sentence we do not decode (AIS, GSV, MTW, ...)
    const NmeaRecord& ours = it->second;
    const nlohmann::json j = nlohmann::json::parse(line);
    const std::string cls = j.value("class", "");
    SCOPED_TRACE(log + ":" + std::to_string(current) + " " + line);
    const NmeaSentence s = ours.sentence;
    const bool position = s == NmeaSentence::kGga || s == NmeaSentence::kRmc || s == NmeaSentence::kGll;
    if (cls == "TPV") {
      if (position && j.contains("lat") && ours.valid) {
        EXPECT_NEAR(ours.latitude_deg, j["lat"].get<double>(), 5e-10);
        EXPECT_NEAR(ours.longitude_deg, j["lon"].get<double>(), 5e-10);
        ++compared;
      }
      if (s == NmeaSentence::kGga && j.contains("altMSL")) {
        EXPECT_NEAR(ours.altitude_msl_m, j["altMSL"].get<double>(), 5e-5);
        ++compared;
      }
      if ((s == NmeaSentence::kRmc || s == NmeaSentence::kVtg) && j.contains("speed")) {
        EXPECT_NEAR(ours.speed_mps, j["speed"].get<double>(), 5e-4);
        ++compared;
      }
      if ((s == NmeaSentence::kRmc || s == NmeaSentence::kVtg) && j.contains("track")) {
        EXPECT_NEAR(ours.course_deg, j["track"].get<double>(), 5e-5);
        ++compared;
      }
      if (s != NmeaSentence::kZda && j.contains("time") && !std::isnan(ours.time_of_day_s)) {
        // gpsd prints "YYYY-MM-DDThh:mm:ss.sssZ".
        const std::string t = j["time"];
        std::tm tm{};
        std::istringstream(t.substr(0, 19)) >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
        const double gpsd_s = static_cast<double>(timegm(&tm)) + std::stod(t.substr(19, 4));
        EXPECT_NEAR(ours.time_s, gpsd_s - time_shift_s, 1e-3);
        ++compared;
      }
    } else if (cls == "ATT" && s == NmeaSentence::kHdt && j.contains("heading")) {
      EXPECT_NEAR(ours.heading_deg, j["heading"].get<double>(), 5e-4);
      ++compared;
    }
  }
  EXPECT_GT(compared, 10) << log;
}

TEST(NmeaRealData, SaabAisGpsMatchesGpsd) { CompareWithGpsd("saab-r4.log", 0.0); }
TEST(NmeaRealData, HumminbirdMatchesGpsd) { CompareWithGpsd("humminbird-M37.log", 0.0); }
TEST(NmeaRealData, SounderMatchesGpsd) { CompareWithGpsd("sounder.log", 0.0); }
// The OxTS log's RMC date is 2014-02-19; gpsd's regression output moved it
// 1024 GPS weeks on (2033-10-05), its week-rollover guess. We keep the date as sent.
TEST(NmeaRealData, OxtsMatchesGpsdUpToItsWeekRollover) { CompareWithGpsd("rst39.log", 1024 * 7 * 86400.0); }

TEST(NmeaRealData, DepthAndAttitudeSentences) {
  NmeaReader sounder(NavLog("nmea_0183/sounder.log"));
  NmeaRecord r;
  int dbt = 0;
  while (sounder.Next(&r)) {
    if (r.sentence != NmeaSentence::kDbt) continue;
    ++dbt;
    EXPECT_GT(r.depth_m, 2.0);
    EXPECT_LT(r.depth_m, 3.0);
  }
  EXPECT_EQ(dbt, 122);
  NmeaReader oxts(NavLog("nmea_0183/rst39.log"));
  int pashr = 0;
  while (oxts.Next(&r)) {
    if (r.sentence != NmeaSentence::kPashr) continue;
    if (pashr++ == 0) {
      EXPECT_DOUBLE_EQ(r.heading_deg, 10.51);
      EXPECT_DOUBLE_EQ(r.roll_deg, 0.39);
      EXPECT_DOUBLE_EQ(r.pitch_deg, -0.79);
      EXPECT_TRUE(std::isnan(r.time_s));  // before the first RMC: no date yet
    }
  }
  EXPECT_EQ(pashr, 100);
  NmeaReader humminbird(NavLog("nmea_0183/humminbird-M37.log"));
  int dpt = 0;
  while (humminbird.Next(&r)) dpt += r.sentence == NmeaSentence::kDpt;
  EXPECT_EQ(dpt, 33);
}

// The CLI prints the same values, one row per record.
TEST(NavDecodeRealData, CsvRowsMatchTheParser) {
  const fs::path dir = testing::FreshDir("nav_decode_csv");
  const fs::path csv = dir / "a.csv";
  std::string output;
  ASSERT_EQ(testing::RunCommand(testing::SeamapBinary() + " -q nav-decode " + NavLog("rdi_pd0/LA100204.PD0").string() +
                                    " --format pd0 --output " + csv.string(),
                                &output),
            0)
      << output;
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("time_s,record,byte_offset,ensemble_number,heading_deg,", 0), 0u) << header;
  int rows = 0, bt = 0;
  while (std::getline(in, line)) {
    ++rows;
    bt += line.find(",PD0_BT,") != std::string::npos;
  }
  EXPECT_EQ(rows, 107);
  EXPECT_EQ(bt, 52);
  EXPECT_NE(testing::RunCommand(testing::SeamapBinary() + " nav-decode " + csv.string() + " --format gps", &output), 0);
  EXPECT_NE(output.find("--format must be pd0 or nmea"), std::string::npos) << output;
}

}  // namespace
}  // namespace seamap
