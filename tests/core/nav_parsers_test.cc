// PD0 and NMEA parsers on constructed input: round trips, checksums,
// corruption and resynchronisation, date carrying.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "seamap/core/error.h"
#include "seamap/nav/clock.h"
#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"
#include "support/test_support.h"

namespace seamap {
namespace {

Pd0Ensemble SampleEnsemble(int number, bool bottom_track) {
  Pd0Ensemble e;
  e.fixed.firmware_version = 34;
  e.fixed.firmware_revision = 11;
  e.fixed.system_config = 0x4243;  // 600 kHz, 30 deg, 4-beam Janus, head attached
  e.fixed.num_beams = 4;
  e.fixed.num_cells = 3;
  e.fixed.cell_length_cm = 200;
  e.fixed.coordinate_transform = 0x17;  // ship, tilts, 3-beam, bin mapping
  e.fixed.heading_alignment_cdeg = -4500;
  e.fixed.serial_number = 223;
  Pd0VariableLeader& v = e.variable;
  v.ensemble_number = 65536 + number;
  v.rtc = {12, 1, 10, 16, 36, 14, 30};
  v.has_y2k_clock = true;
  v.y2k_rtc = {20, 12, 1, 10, 16, 36, 14, 30};
  v.speed_of_sound_mps = 1500;
  v.transducer_depth_dm = 123;
  v.heading_cdeg = 33710;
  v.pitch_cdeg = -2739;
  v.roll_cdeg = 149;
  v.temperature_cdegc = -150;
  v.pressure_dapa = -948;
  v.error_status = 0x01000200;
  e.velocity.present = true;
  e.velocity.values = {23, -62, 84, 0, -32768, 5, 6, 7, 100, -100, 1000, -1000};
  e.percent_good.present = true;
  e.percent_good.values = {0, 0, 100, 0, 20, 0, 80, 0, 100, 0, 0, 0};
  if (bottom_track) {
    Pd0BottomTrack& t = e.bottom_track;
    t.present = true;
    t.pings_per_ensemble = 5;
    t.range_cm = {6360, 6508, 5448, 70000};
    t.velocity_mmps = {594, 175, 466, -32768};
    t.correlation = {252, 249, 255, 0};
    t.max_depth_dm = 2660;
  }
  return e;
}

void ExpectSame(const Pd0Ensemble& a, const Pd0Ensemble& b) {
  EXPECT_EQ(a.fixed.system_config, b.fixed.system_config);
  EXPECT_EQ(a.fixed.num_cells, b.fixed.num_cells);
  EXPECT_EQ(a.fixed.coordinate_transform, b.fixed.coordinate_transform);
  EXPECT_EQ(a.fixed.heading_alignment_cdeg, b.fixed.heading_alignment_cdeg);
  EXPECT_EQ(a.fixed.serial_number, b.fixed.serial_number);
  EXPECT_EQ(a.variable.ensemble_number, b.variable.ensemble_number);
  EXPECT_EQ(a.variable.rtc, b.variable.rtc);
  EXPECT_EQ(a.variable.y2k_rtc, b.variable.y2k_rtc);
  EXPECT_EQ(a.variable.heading_cdeg, b.variable.heading_cdeg);
  EXPECT_EQ(a.variable.pitch_cdeg, b.variable.pitch_cdeg);
  EXPECT_EQ(a.variable.roll_cdeg, b.variable.roll_cdeg);
  EXPECT_EQ(a.variable.temperature_cdegc, b.variable.temperature_cdegc);
  EXPECT_EQ(a.variable.transducer_depth_dm, b.variable.transducer_depth_dm);
  EXPECT_EQ(a.variable.pressure_dapa, b.variable.pressure_dapa);
  EXPECT_EQ(a.variable.error_status, b.variable.error_status);
  EXPECT_EQ(a.velocity.values, b.velocity.values);
  EXPECT_EQ(a.percent_good.values, b.percent_good.values);
  EXPECT_FALSE(b.correlation.present);
  EXPECT_EQ(a.bottom_track.present, b.bottom_track.present);
  EXPECT_EQ(a.bottom_track.range_cm, b.bottom_track.range_cm);
  EXPECT_EQ(a.bottom_track.velocity_mmps, b.bottom_track.velocity_mmps);
  EXPECT_EQ(a.bottom_track.correlation, b.bottom_track.correlation);
  EXPECT_EQ(a.bottom_track.max_depth_dm, b.bottom_track.max_depth_dm);
}

fs::path WriteBytes(const fs::path& dir, const std::string& name, const std::vector<uint8_t>& bytes) {
  const fs::path path = dir / name;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return path;
}

TEST(Pd0, EncodeDecodeRoundTrip) {
  const fs::path dir = testing::FreshDir("pd0_round_trip");
  std::vector<uint8_t> bytes;
  for (int i = 0; i < 3; ++i) {
    const std::vector<uint8_t> e = EncodePd0Ensemble(SampleEnsemble(i, i != 1));
    bytes.insert(bytes.end(), e.begin(), e.end());
  }
  Pd0Reader reader(WriteBytes(dir, "a.pd0", bytes));
  Pd0Ensemble e;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(reader.Next(&e));
    ExpectSame(SampleEnsemble(i, i != 1), e);
  }
  EXPECT_FALSE(reader.Next(&e));
  EXPECT_EQ(reader.num_good(), 3);
  EXPECT_EQ(reader.num_bad(), 0);
  EXPECT_EQ(reader.bytes_skipped(), 0);
  EXPECT_EQ(e.fixed.FrequencyKhz(), 600);
  EXPECT_EQ(e.fixed.Frame(), Pd0Frame::kShip);
  EXPECT_TRUE(e.fixed.TiltsUsed());
  EXPECT_EQ(e.fixed.BeamAngleCode(), 2);
  EXPECT_EQ(e.fixed.BeamConfigCode(), 4);
  EXPECT_DOUBLE_EQ(e.TimeS(), UtcToUnix(2012, 1, 10, 16, 36, 14.30));
  EXPECT_EQ(e.bottom_track.range_cm[3], 70000u);  // the MSB byte carries ranges above 655 m
}

TEST(Pd0, CorruptTruncatedAndGarbageEnsemblesAreSkippedAndCounted) {
  const fs::path dir = testing::FreshDir("pd0_corrupt");
  const std::vector<uint8_t> good = EncodePd0Ensemble(SampleEnsemble(0, true));
  std::vector<uint8_t> bytes = {0x01, 0x7F, 0x02, 0x03};  // garbage with a lone 0x7F
  bytes.insert(bytes.end(), good.begin(), good.end());
  std::vector<uint8_t> corrupt = EncodePd0Ensemble(SampleEnsemble(1, true));
  corrupt[40] ^= 0x10;  // a bit flip in the fixed leader
  const size_t corrupt_offset = bytes.size();
  bytes.insert(bytes.end(), corrupt.begin(), corrupt.end());
  bytes.insert(bytes.end(), good.begin(), good.end());
  const size_t truncated_offset = bytes.size();
  bytes.insert(bytes.end(), good.begin(), good.begin() + 100);  // cut off
  const fs::path path = WriteBytes(dir, "b.pd0", bytes);
  Pd0Reader reader(path);
  Pd0Ensemble e;
  int n = 0;
  while (reader.Next(&e)) {
    EXPECT_EQ(e.variable.ensemble_number, 65536u);
    ++n;
  }
  EXPECT_EQ(n, 2);
  EXPECT_EQ(reader.num_bad(), 2);
  ASSERT_EQ(reader.warnings().size(), 2u);
  EXPECT_NE(reader.warnings()[0].find(path.string() + ": byte " + std::to_string(corrupt_offset) + ": checksum"),
            std::string::npos)
      << reader.warnings()[0];
  EXPECT_NE(reader.warnings()[1].find("byte " + std::to_string(truncated_offset) + ": truncated"), std::string::npos)
      << reader.warnings()[1];
}

TEST(Pd0, InconsistentOffsetsAreRejectedEvenWithAGoodChecksum) {
  const fs::path dir = testing::FreshDir("pd0_offsets");
  std::vector<uint8_t> e = EncodePd0Ensemble(SampleEnsemble(0, false));
  const size_t size = e[2] | (e[3] << 8);
  e[8] = 0xF0;  // second data type's offset past the end
  e[9] = 0x0F;
  uint32_t sum = 0;
  for (size_t i = 0; i < size; ++i) sum += e[i];
  e[size] = sum & 0xFF;
  e[size + 1] = (sum >> 8) & 0xFF;
  Pd0Reader reader(WriteBytes(dir, "c.pd0", e));
  Pd0Ensemble out;
  EXPECT_FALSE(reader.Next(&out));
  EXPECT_EQ(reader.num_bad(), 1);
  ASSERT_FALSE(reader.warnings().empty());
  EXPECT_NE(reader.warnings()[0].find("offset"), std::string::npos) << reader.warnings()[0];
}

TEST(Pd0, MissingFileIsAnIoError) {
  EXPECT_THROW(Pd0Reader("/nonexistent/x.pd0"), Error);
}

std::vector<NmeaRecord> ReadAll(const fs::path& path, NmeaReader** keep = nullptr) {
  static std::unique_ptr<NmeaReader> reader;
  reader = std::make_unique<NmeaReader>(path);
  std::vector<NmeaRecord> out;
  NmeaRecord r;
  while (reader->Next(&r)) out.push_back(r);
  if (keep != nullptr) *keep = reader.get();
  return out;
}


TEST(Nmea, ChecksumIsVerified) {
  EXPECT_TRUE(NmeaChecksumOk("$HEHDT,4.0,T*2B"));
  EXPECT_FALSE(NmeaChecksumOk("$HEHDT,4.1,T*2B"));
  EXPECT_FALSE(NmeaChecksumOk("$HEHDT,4.0,T"));
  EXPECT_FALSE(NmeaChecksumOk("$HEHDT,4.0,T*2G"));
}

TEST(Nmea, DecodesEverySupportedSentence) {
  const fs::path dir = testing::FreshDir("nmea_sentences");
  const std::string text =
      NmeaWithChecksum("$GPZDA,235959.50,31,12,2025,00,00") + "\r\n" +
      NmeaWithChecksum("$GPGGA,235959.75,4205.733715,N,08802.040978,W,2,08,1.0,221.921,M,-33.8,M,3,0138") + "\n" +
      NmeaWithChecksum("$INHDT,271.5,T") + "\n" +
      NmeaWithChecksum("$PASHR,000000.250,010.51,T,+00.39,-00.79,-00.84,0.151,0.075,0.555,1,0") + "\n" +
      NmeaWithChecksum("$GNRMC,000001.00,A,4205.733476,N,08802.041110,W,9.415,21.404,010126,3.8,W,D") + "\n" +
      NmeaWithChecksum("$GPVTG,21.4,T,17.6,M,9.415,N,17.437,K,D") + "\n" +
      NmeaWithChecksum("$SDDBT,7.7,f,2.3,M,1.3,F") + "\n" + NmeaWithChecksum("$SDDBT,7.7,f,,M,1.3,F") + "\n" +
      NmeaWithChecksum("$INDPT,2.5,0.3") + "\n" + NmeaWithChecksum("$ECGLL,5119.881,N,00125.169,E,000002,V,D") + "\n" +
      NmeaWithChecksum("$GPGSV,3,1,11,03,03,111,00") + "\n";
  NmeaReader* reader = nullptr;
  const std::vector<NmeaRecord> r = ReadAll(testing::WriteText(dir, "a.log", text), &reader);
  ASSERT_EQ(r.size(), 10u);
  EXPECT_EQ(reader->num_unsupported(), 1);  // GSV
  const double new_year = UtcToUnix(2026, 1, 1, 0, 0, 0.0);
  EXPECT_EQ(r[0].sentence, NmeaSentence::kZda);
  EXPECT_DOUBLE_EQ(r[0].time_s, new_year - 0.5);
  EXPECT_EQ(r[1].sentence, NmeaSentence::kGga);
  EXPECT_EQ(std::string(r[1].talker), "GP");
  EXPECT_DOUBLE_EQ(r[1].time_s, new_year - 0.25);
  EXPECT_NEAR(r[1].latitude_deg, 42 + 5.733715 / 60, 1e-12);
  EXPECT_NEAR(r[1].longitude_deg, -(88 + 2.040978 / 60), 1e-12);
  EXPECT_EQ(r[1].fix_quality, 2);
  EXPECT_EQ(r[1].num_satellites, 8);
  EXPECT_DOUBLE_EQ(r[1].altitude_msl_m, 221.921);
  EXPECT_DOUBLE_EQ(r[1].geoid_separation_m, -33.8);
  EXPECT_EQ(r[2].sentence, NmeaSentence::kHdt);
  EXPECT_DOUBLE_EQ(r[2].heading_deg, 271.5);
  EXPECT_DOUBLE_EQ(r[2].time_s, r[1].time_s);  // untimed: the latest timed sentence's time
  // PASHR after midnight: the carried date rolls over.
  EXPECT_EQ(r[3].sentence, NmeaSentence::kPashr);
  EXPECT_EQ(std::string(r[3].talker), "");
  EXPECT_DOUBLE_EQ(r[3].time_s, new_year + 0.25);
  EXPECT_DOUBLE_EQ(r[3].roll_deg, 0.39);
  EXPECT_DOUBLE_EQ(r[3].pitch_deg, -0.79);
  EXPECT_DOUBLE_EQ(r[3].heave_m, -0.84);
  EXPECT_DOUBLE_EQ(r[3].heading_sigma_deg, 0.555);
  EXPECT_EQ(r[4].sentence, NmeaSentence::kRmc);
  EXPECT_DOUBLE_EQ(r[4].time_s, new_year + 1.0);
  EXPECT_NEAR(r[4].speed_mps, 9.415 * 1852 / 3600, 1e-12);
  EXPECT_DOUBLE_EQ(r[4].course_deg, 21.404);
  EXPECT_DOUBLE_EQ(r[4].magnetic_variation_deg, -3.8);
  EXPECT_TRUE(r[4].valid);
  EXPECT_EQ(r[5].sentence, NmeaSentence::kVtg);
  EXPECT_DOUBLE_EQ(r[5].magnetic_course_deg, 17.6);
  EXPECT_EQ(r[6].sentence, NmeaSentence::kDbt);
  EXPECT_DOUBLE_EQ(r[6].depth_m, 2.3);
  EXPECT_NEAR(r[7].depth_m, 7.7 * 0.3048, 1e-12);  // metres empty: from feet
  EXPECT_EQ(r[8].sentence, NmeaSentence::kDpt);
  EXPECT_DOUBLE_EQ(r[8].depth_m, 2.5);
  EXPECT_DOUBLE_EQ(r[8].transducer_offset_m, 0.3);
  EXPECT_EQ(r[9].sentence, NmeaSentence::kGll);
  EXPECT_FALSE(r[9].valid);
  EXPECT_DOUBLE_EQ(r[9].time_s, new_year + 2.0);
}

TEST(Nmea, NoDateMeansNoUnixTime) {
  const fs::path dir = testing::FreshDir("nmea_nodate");
  const std::vector<NmeaRecord> r =
      ReadAll(testing::WriteText(dir, "a.log", NmeaWithChecksum("$ECGLL,5119.881,N,00125.169,E,164326,A,D") + "\n"));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(std::isnan(r[0].time_s));
  EXPECT_DOUBLE_EQ(r[0].time_of_day_s, 16 * 3600 + 43 * 60 + 26);
}

TEST(Nmea, BadChecksumsAndMalformedFieldsAreSkippedWithTheirLine) {
  const fs::path dir = testing::FreshDir("nmea_bad");
  const std::string text = "# comment\n" + NmeaWithChecksum("$INHDT,271.5,T") + "\n" + "$INHDT,271.5,T*00\n" +
                           NmeaWithChecksum("$GPGGA,12345,4205.7,N,08802.0,W,1,08,1.0,1.0,M,,,,") + "\n" +
                           NmeaWithChecksum("$GPGGA,123456,4275.7,N,08802.0,W,1,08,1.0,1.0,M,,,,") + "\n" + "garbage\n" +
                           "!AIVDM,1,1,,A,13u?etPv2;0n:dDPwUM1U1Cb069D,0*24\n" + NmeaWithChecksum("$INHDT,1.5,T") + "\n";
  NmeaReader* reader = nullptr;
  const fs::path path = testing::WriteText(dir, "a.log", text);
  const std::vector<NmeaRecord> r = ReadAll(path, &reader);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1].line, 8);
  EXPECT_EQ(reader->num_bad_checksum(), 1);
  EXPECT_EQ(reader->num_malformed(), 3);
  ASSERT_EQ(reader->warnings().size(), 4u);
  EXPECT_NE(reader->warnings()[0].find(testing::At(path, 3) + " bad or missing checksum"), std::string::npos)
      << reader->warnings()[0];
  EXPECT_NE(reader->warnings()[1].find(testing::At(path, 4) + " field 1 '12345' is not a time"), std::string::npos)
      << reader->warnings()[1];
  EXPECT_NE(reader->warnings()[2].find(testing::At(path, 5) + " field 2 '4275.7' is not an angle"), std::string::npos)
      << reader->warnings()[2];
  EXPECT_NE(reader->warnings()[3].find(testing::At(path, 6) + " not an NMEA sentence"), std::string::npos)
      << reader->warnings()[3];
}

TEST(Clock, UtcToUnix) {
  EXPECT_DOUBLE_EQ(UtcToUnix(1970, 1, 1, 0, 0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(UtcToUnix(2012, 1, 10, 16, 36, 14.3), 1326213374.3);
  EXPECT_DOUBLE_EQ(UtcToUnix(2024, 2, 29, 0, 0, 0.0), 1709164800.0);
  EXPECT_TRUE(std::isnan(UtcToUnix(2023, 2, 29, 0, 0, 0.0)));
  EXPECT_TRUE(std::isnan(UtcToUnix(2023, 1, 1, 24, 0, 0.0)));
}

}  // namespace
}  // namespace seamap
