// The damaged-input corpus: mutation classes of the tiny survey, each either
// a clear error naming the file (and the record where there is one) with
// nothing written, or an ingest that completes with the damage skipped and
// listed where a user sees it (skipped_images.json, nav_diagnostics.json and
// so the report), the pairs kept within their sigma of the undamaged
// survey's, and no NaN or infinity in any file it writes. The whole pipeline
// on a survey damaged in many ways at once: tests/integration/run_test.cc.
#include <sys/stat.h>

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/ingest/ingest.h"
#include "seamap/nav/nmea.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

using testing::ReadLines;
using testing::WriteLines;

// Line `k` of `file` (0 = the header) with CSV field `field` set to `value`.
void SetCsvField(const fs::path& file, size_t k, size_t field, const std::string& value) {
  std::vector<std::string> lines = ReadLines(file);
  lines.at(k) = testing::WithCsvField(lines.at(k), field, value);
  WriteLines(file, lines);
}

// Line `k` of an NMEA log with field `field` set to `value`, its checksum right.
void SetNmeaField(const fs::path& file, size_t k, size_t field, const std::string& value) {
  std::vector<std::string> lines = ReadLines(file);
  lines.at(k) = testing::WithNmeaField(lines.at(k), field, value);
  WriteLines(file, lines);
}

void SetLine(const fs::path& file, size_t k, const std::string& text) {
  std::vector<std::string> lines = ReadLines(file);
  lines.at(k) = text;
  WriteLines(file, lines);
}

void Replace(const fs::path& file, const std::string& from, const std::string& to) {
  std::string text = ReadTextFile(file);
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from << " in " << file;
  text.replace(at, from.size(), to);
  std::ofstream(file, std::ios::binary) << text;
}

void WriteBytes(const fs::path& file, const std::string& bytes) { std::ofstream(file, std::ios::binary) << bytes; }

// The calibration file's baseline (T) times `factor`.
void ScaleBaseline(const fs::path& calib, double factor) {
  std::string c = ReadTextFile(calib);
  size_t d = c.find("data: [", c.find("T: !!opencv-matrix")) + 7;
  for (int k = 0; k < 3; ++k) {
    const size_t e = c.find_first_of(",]", d);
    // Trailing blanks and line breaks stay where they were.
    const size_t start = c.find_first_not_of(" \n", d);
    c.replace(start, e - start, fmt::format("{}", std::stod(c.substr(start, e - start)) * factor));
    d = c.find_first_of(",]", start) + 1;
  }
  WriteBytes(calib, c);
}

cv::Mat Picture(const fs::path& file) { return cv::imread(file.string(), cv::IMREAD_UNCHANGED); }

void Fill(const fs::path& file, double value) {
  const cv::Mat like = Picture(file);
  ASSERT_TRUE(cv::imwrite(file.string(), cv::Mat(like.size(), like.type(), cv::Scalar::all(value))));
}

// A mutation of the mission folder `m`, and what ingest must do with it.
struct Mutation {
  const char* name;
  std::function<void(const fs::path& m)> apply;
  enum Outcome { kError, kSkipped } outcome;
  // kError: the message names this file of the mission (with ":LINE" when
  // the record has one); kSkipped: the skip lists name it.
  std::string where;
  std::string fragment;             // in the message, or in the skip's reason
  std::string navigation = "auto";  // auto: the raw sensor logs; solution: nav.csv
};

// `where` in mission `m` as messages and skip lists begin: "PATH[:LINE]:".
std::string PathIn(const fs::path& m, const std::string& where) {
  return where.empty() ? "" : (m / where).string() + ":";
}

// Every skip ingest listed: "WHERE: WHY" lines.
std::string SkipLists(const Workspace& w) {
  std::string listed;
  for (const SkippedPair& p : ReadSkippedPairs(w.Ingest().SkippedImages().string())) {
    listed += fmt::format("{}:{}: {}: {}\n", p.source, p.line, p.image, p.why);
  }
  const nlohmann::json d = nlohmann::json::parse(ReadTextFile(w.Ingest().NavDiagnostics()));
  for (const auto& s : d["sensors"]) {
    for (const auto& k : s["skipped"])
      listed += k["where"].get<std::string>() + ": " + k["why"].get<std::string>() + "\n";
  }
  for (const PositionFix& f : ReadFixes(w.Ingest().Fixes().string())) {
    if (!f.accepted) listed += fmt::format("fix at {:.3f} s: rejected by the gate\n", f.time_s);
  }
  return listed;
}

// The kept pairs' priors against the undamaged survey's, within 3 sigma of
// the damaged priors (a skipped fix or ensemble moves them, within what they
// claim), matched by image name.
void ExpectWithinSigmaOfClean(const Workspace& damaged, const Workspace& clean) {
  const auto pairs = ReadImageList(damaged.Ingest().Images().string());
  const auto priors = ReadPosePriors(damaged.Ingest().PosePriors().string());
  const auto clean_pairs = ReadImageList(clean.Ingest().Images().string());
  const auto clean_priors = ReadPosePriors(clean.Ingest().PosePriors().string());
  std::map<std::string, size_t> clean_of;
  for (size_t i = 0; i < clean_pairs.size(); ++i) clean_of[fs::path(clean_pairs[i].left).filename().string()] = i;
  ASSERT_GE(pairs.size(), clean_pairs.size() * 9 / 10);
  for (size_t i = 0; i < pairs.size(); ++i) {
    const PosePrior& p = priors[i];
    const PosePrior& c = clean_priors.at(clean_of.at(fs::path(pairs[i].left).filename().string()));
    ASSERT_TRUE(p.position_ned_m.allFinite() && p.rpy_rad.allFinite() && p.covariance.allFinite()) << i;
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(p.position_ned_m[k] - c.position_ned_m[k]), 3 * std::sqrt(p.covariance(k, k)) + 1e-3)
          << pairs[i].left << " axis " << k;
      EXPECT_LE(std::abs(std::remainder(p.rpy_rad[k] - c.rpy_rad[k], 2 * M_PI)),
                3 * std::sqrt(p.covariance(3 + k, 3 + k)) + 1e-3)
          << pairs[i].left << " angle " << k;
    }
  }
}

std::vector<Mutation> Corpus() {
  const std::string att = "nav/raw/attitude.nmea", depth = "nav/raw/depth.csv", dvl = "nav/raw/dvl.pd0";
  const std::string nav = "nav/nav.csv", fixes = "nav/usbl.csv", calib = "calib/stereo.yaml",
                    index = "images/index.csv";
  auto image = [](const fs::path& m, const char* name) { return m / "images" / name; };
  using M = Mutation;
  return {
      // Images: the pair is skipped, named with its index line and why.
      {"truncated image",
       [=](const fs::path& m) {
         std::string b = ReadTextFile(image(m, "pair00003_right.png"));
         WriteBytes(image(m, "pair00003_right.png"), b.substr(0, b.size() / 2));
       },
       M::kSkipped, index + ":5", "does not decode (truncated or corrupted)"},
      {"8 bytes overwritten mid-image",
       [=](const fs::path& m) {
         std::string b = ReadTextFile(image(m, "pair00004_left.png"));
         b.replace(b.size() / 2, 8, std::string(8, '\xa5'));
         WriteBytes(image(m, "pair00004_left.png"), b);
       },
       M::kSkipped, index + ":6", "does not decode"},
      {"zero-byte image", [=](const fs::path& m) { WriteBytes(image(m, "pair00005_left.png"), ""); }, M::kSkipped,
       index + ":7", "unreadable image"},
      {"text as an image", [=](const fs::path& m) { WriteBytes(image(m, "pair00005_right.png"), "not a picture\n"); },
       M::kSkipped, index + ":7", "unreadable image"},
      {"missing left image", [=](const fs::path& m) { fs::remove(image(m, "pair00006_left.png")); }, M::kSkipped,
       index + ":8", "image missing"},
      {"missing right image (no partner)", [=](const fs::path& m) { fs::remove(image(m, "pair00007_right.png")); },
       M::kSkipped, index + ":9", "image missing"},
      {"a folder as an image",
       [=](const fs::path& m) {
         fs::remove(image(m, "pair00008_left.png"));
         fs::create_directory(image(m, "pair00008_left.png"));
       },
       M::kSkipped, index + ":10", "is a folder, not a file"},
      {"a FIFO as an image",
       [=](const fs::path& m) {
         fs::remove(image(m, "pair00009_right.png"));
         ASSERT_EQ(mkfifo(image(m, "pair00009_right.png").c_str(), 0644), 0);
       },
       M::kSkipped, index + ":11", "not a regular file"},
      {"black frame", [=](const fs::path& m) { Fill(image(m, "pair00010_left.png"), 0); }, M::kSkipped, index + ":12",
       "blank frame"},
      {"saturated frame", [=](const fs::path& m) { Fill(image(m, "pair00011_right.png"), 255); }, M::kSkipped,
       index + ":13", "saturated frame"},
      {"noise instead of the right image",
       [=](const fs::path& m) {
         cv::Mat noise(Picture(image(m, "pair00012_right.png")).size(),
                       Picture(image(m, "pair00012_right.png")).type());
         cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(256));
         cv::imwrite(image(m, "pair00012_right.png").string(), noise);
       },
       M::kSkipped, index + ":14", "the pair does not match"},
      {"the right image of another moment",
       [=](const fs::path& m) {
         fs::copy_file(image(m, "pair00020_right.png"), image(m, "pair00013_right.png"),
                       fs::copy_options::overwrite_existing);
       },
       M::kSkipped, index + ":15", "the pair does not match"},
      {"right image a copy of the left",
       [=](const fs::path& m) {
         fs::copy_file(image(m, "pair00014_left.png"), image(m, "pair00014_right.png"),
                       fs::copy_options::overwrite_existing);
       },
       M::kSkipped, index + ":16", "the same picture as the left"},
      {"left and right exchanged",
       [=](const fs::path& m) {
         fs::rename(image(m, "pair00015_left.png"), image(m, "tmp.png"));
         fs::rename(image(m, "pair00015_right.png"), image(m, "pair00015_left.png"));
         fs::rename(image(m, "tmp.png"), image(m, "pair00015_right.png"));
       },
       M::kSkipped, index + ":17", "the pair is swapped"},
      {"image of the wrong size",
       [=](const fs::path& m) {
         cv::imwrite(image(m, "pair00016_left.png").string(), cv::Mat(100, 120, CV_8UC1, cv::Scalar(9)));
       },
       M::kSkipped, index + ":18", "image is 120x100, the calibration expects 320x240"},
      {"pixels that are not 8- or 16-bit unsigned",
       [=](const fs::path& m) {
         cv::Mat f;
         Picture(image(m, "pair00017_left.png")).convertTo(f, CV_32F);
         cv::imwrite(image(m, "x.tif").string(), f);
         fs::rename(image(m, "x.tif"), image(m, "pair00017_left.png"));
       },
       M::kSkipped, index + ":19", "pixels: expected 8- or 16-bit unsigned integers"},
      // The image index: errors naming the line.
      {"index: duplicate time",
       [=](const fs::path& m) {
         std::vector<std::string> l = ReadLines(m / index);
         l[3] = l[2].substr(0, l[2].find(',')) + l[3].substr(l[3].find(','));
         WriteLines(m / index, l);
       },
       M::kError, index + ":4", "duplicate time_s"},
      {"index: time backwards", [=](const fs::path& m) { SetCsvField(m / index, 6, 0, "1714521600.5"); }, M::kError,
       index + ":7", "is before the previous record"},
      {"index: no right column",
       [=](const fs::path& m) { Replace(m / index, "time_s,left,right", "time_s,left,rite"); }, M::kError, index + ":1",
       "missing required column 'right'"},
      {"index: an empty file name", [=](const fs::path& m) { SetCsvField(m / index, 9, 2, ""); }, M::kError,
       index + ":10", "expected an image file name"},
      {"index: a row with a missing field", [=](const fs::path& m) { SetLine(m / index, 11, "1714521613.5,a.png"); },
       M::kError, index + ":12", "expected 3 fields"},
      {"index: a path leaving the mission",
       [=](const fs::path& m) { SetCsvField(m / index, 4, 1, "../../../etc/passwd"); }, M::kError, index + ":5",
       "outside the mission folder"},
      {"index: an absolute path", [=](const fs::path& m) { SetCsvField(m / index, 4, 1, "/etc/passwd"); }, M::kError,
       index + ":5", "outside the mission folder"},
      {"image symlink leaving the mission",
       [=](const fs::path& m) {
         fs::rename(image(m, "pair00003_left.png"), m.parent_path() / "elsewhere.png");
         fs::create_symlink(m.parent_path() / "elsewhere.png", image(m, "pair00003_left.png"));
       },
       M::kError, index + ":5", "symlink leaving it"},
      // Raw attitude (NMEA): the sentence is skipped and listed.
      {"NMEA: empty heading", [=](const fs::path& m) { SetNmeaField(m / att, 20, 2, ""); }, M::kSkipped, att + ":21",
       "no heading"},
      {"NMEA: NaN roll", [=](const fs::path& m) { SetNmeaField(m / att, 30, 4, "nan"); }, M::kSkipped, att + ":31",
       "not a finite number"},
      {"NMEA: heading 999.99 deg", [=](const fs::path& m) { SetNmeaField(m / att, 40, 2, "999.99"); }, M::kSkipped,
       att + ":41", "heading 999.99 deg outside"},
      {"NMEA: roll 1e308", [=](const fs::path& m) { SetNmeaField(m / att, 50, 4, "+1e308"); }, M::kSkipped, att + ":51",
       "roll 1e+308 deg outside"},
      {"NMEA: bad checksum",
       [=](const fs::path& m) {
         std::vector<std::string> l = ReadLines(m / att);
         l[60][12] = l[60][12] == '1' ? '2' : '1';
         WriteLines(m / att, l);
       },
       M::kSkipped, att + ":61", "checksum"},
      {"NMEA: sentence cut short",
       [=](const fs::path& m) {
         std::vector<std::string> l = ReadLines(m / att);
         l[70] = l[70].substr(0, 20);
         WriteLines(m / att, l);
       },
       M::kSkipped, att + ":71", "checksum"},
      {"NMEA: binary garbage line",
       [=](const fs::path& m) { SetLine(m / att, 80, std::string("\x01\xff\xfe garbage", 11)); }, M::kSkipped,
       att + ":81", "not an NMEA sentence"},
      // Raw depth (CSV).
      {"depth 1e30", [=](const fs::path& m) { SetCsvField(m / depth, 60, 1, "1e30"); }, M::kSkipped, depth + ":61",
       "depth 1e+30 m outside"},
      {"depth: not a number", [=](const fs::path& m) { SetCsvField(m / depth, 70, 1, "12,5"); }, M::kSkipped,
       depth + ":71", "expected 2 fields"},
      {"depth: time backwards", [=](const fs::path& m) { SetCsvField(m / depth, 80, 0, "1714521600.05"); }, M::kSkipped,
       depth + ":81", "not after the previous record"},
      // Raw DVL (PD0).
      {"PD0: a corrupted byte (checksum)",
       [=](const fs::path& m) {
         std::string b = ReadTextFile(m / dvl);
         b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 0x5a);
         WriteBytes(m / dvl, b);
       },
       M::kSkipped, dvl, "checksum"},
      {"PD0: the last ensemble cut short",
       [=](const fs::path& m) {
         std::string b = ReadTextFile(m / dvl);
         WriteBytes(m / dvl, b.substr(0, b.size() - 40));
       },
       M::kSkipped, dvl, "truncated"},
      {"PD0: the log cut before the images end",
       [=](const fs::path& m) {
         std::string b = ReadTextFile(m / dvl);
         WriteBytes(m / dvl, b.substr(0, b.size() / 2));
       },
       M::kError, dvl, "but the images need"},
      // The logged solution (nav.csv).
      {"nav.csv: NaN latitude", [=](const fs::path& m) { SetCsvField(m / nav, 20, 1, "nan"); }, M::kSkipped,
       nav + ":21", "expected a finite number", "solution"},
      {"nav.csv: empty heading", [=](const fs::path& m) { SetCsvField(m / nav, 40, 7, ""); }, M::kSkipped, nav + ":41",
       "column 'heading_rad'", "solution"},
      {"nav.csv: depth out of range", [=](const fs::path& m) { SetCsvField(m / nav, 50, 3, "1e30"); }, M::kSkipped,
       nav + ":51", "depth 1e+30 m outside", "solution"},
      {"nav.csv: a position jump of one degree",
       [=](const fs::path& m) {
         const double lat = std::stod(SplitCsvLine(ReadLines(m / nav)[80])[1]);
         SetCsvField(m / nav, 80, 1, fmt::format("{:.10f}", lat + 1.0));
       },
       M::kSkipped, nav + ":81", "position jumps", "solution"},
      {"nav.csv: the first record one degree off",
       [=](const fs::path& m) {
         const double lat = std::stod(SplitCsvLine(ReadLines(m / nav)[1])[1]);
         SetCsvField(m / nav, 1, 1, fmt::format("{:.10f}", lat + 1.0));
       },
       M::kSkipped, nav + ":2", "the first record is wrong", "solution"},
      {"nav.csv: time backwards", [=](const fs::path& m) { SetCsvField(m / nav, 90, 0, "1714521600.05"); }, M::kSkipped,
       nav + ":91", "is before the previous record", "solution"},
      {"nav.csv: a step in the position",
       [=](const fs::path& m) {
         std::vector<std::string> l = ReadLines(m / nav);
         for (size_t k = 100; k < l.size(); ++k) {
           std::vector<std::string> f = SplitCsvLine(l[k]);
           f[1] = fmt::format("{:.10f}", std::stod(f[1]) + 0.01);  // 1.1 km north from here on
           std::string j;
           for (size_t i = 0; i < f.size(); ++i) j += (i ? "," : "") + f[i];
           l[k] = j;
         }
         WriteLines(m / nav, l);
       },
       M::kError, nav + ":101", "a step in the logged position", "solution"},
      {"nav.csv: attitude in degrees throughout",
       [=](const fs::path& m) {
         std::vector<std::string> l = ReadLines(m / nav);
         for (size_t k = 1; k < l.size(); ++k) {
           std::vector<std::string> f = SplitCsvLine(l[k]);
           f[7] = fmt::format("{:.4f}", std::stod(f[7]) * 180 / M_PI + 400);
           std::string j;
           for (size_t i = 0; i < f.size(); ++i) j += (i ? "," : "") + f[i];
           l[k] = j;
         }
         WriteLines(m / nav, l);
       },
       M::kError, nav, "expected at least 2 navigation records, found 0 good ones", "solution"},
      // The fixes.
      {"fix: one degree off (the gate rejects it)",
       [=](const fs::path& m) { SetCsvField(m / fixes, 1, 1, "-42.0722883453"); }, M::kSkipped, "",
       "fix at 1714521613.100 s: rejected by the gate"},
      {"fix: zero sigma", [=](const fs::path& m) { SetCsvField(m / fixes, 2, 4, "0"); }, M::kSkipped, fixes + ":3",
       "expected a positive 1-sigma"},
      {"fix: NaN latitude", [=](const fs::path& m) { SetCsvField(m / fixes, 1, 1, "nan"); }, M::kSkipped, fixes + ":2",
       "expected a finite number"},
      // The calibration: errors naming the key.
      {"calibration: baseline in millimetres", [=](const fs::path& m) { ScaleBaseline(m / calib, 1000); },
       M::kError, calib, "T is in metres"},
      // A baseline plausible for a rig but not this one's: the stereo ranges disagree with the altitude's.
      {"calibration: baseline ten times too long", [=](const fs::path& m) { ScaleBaseline(m / calib, 10); },
       M::kError, calib, "times what the navigation's altitude predicts"},
      {"calibration: baseline in decimetres", [=](const fs::path& m) { ScaleBaseline(m / calib, 0.1); }, M::kError,
       calib, "times what the navigation's altitude predicts"},
      {"calibration: a fractional image width",
       [=](const fs::path& m) { Replace(m / calib, "image_width: 320", "image_width: 320.5"); }, M::kError, calib,
       "expected a positive integer number of pixels, found 320.5"},
      {"calibration: focal length of 3 px",
       [=](const fs::path& m) { Replace(m / calib, "data: [ 300.,", "data: [ 3.,"); }, M::kError, calib,
       "fx 3 px for an image 320 px wide"},
      {"calibration: R not a rotation",
       [=](const fs::path& m) {
         std::string c = ReadTextFile(m / calib);
         const size_t r = c.find("R: !!opencv-matrix");
         const size_t d = c.find("data: [", r) + 7;
         c.replace(d, c.find(',', d) - d, " 2.");  // R(0, 0) = 2
         WriteBytes(m / calib, c);
       },
       M::kError, calib, "key 'R': expected a rotation matrix"},
      {"calibration: for another camera (every image the wrong size)",
       [=](const fs::path& m) { Replace(m / calib, "image_width: 320", "image_width: 640"); }, M::kError,
       "images/pair00000_left.png", "35 of 35 pairs have a bad image"},
      // mission.yaml.
      {"mission.yaml: an unknown key", [=](const fs::path& m) { Replace(m / "mission.yaml", "name:", "nmae:"); },
       M::kError, "mission.yaml:2", "unknown key 'nmae'"},
      {"mission.yaml: /dev/zero as a log",
       [=](const fs::path& m) { Replace(m / "mission.yaml", "path: nav/raw/depth.csv", "path: /dev/zero"); }, M::kError,
       "mission.yaml:14", "outside the mission folder"},
      {"mission.yaml: a FIFO as a log",
       [=](const fs::path& m) {
         fs::remove(m / depth);
         ASSERT_EQ(mkfifo((m / depth).c_str(), 0644), 0);
       },
       M::kError, depth, "not a regular file"},
      {"mission.yaml: a log that is missing", [=](const fs::path& m) { fs::remove(m / att); }, M::kError, att, ""},
      {"mission.yaml: origin latitude 200",
       [=](const fs::path& m) { Replace(m / "mission.yaml", "latitude_deg: -43.0723,", "latitude_deg: 200,"); },
       M::kError, "mission.yaml", "latitude"},
  };
}

TEST(DamagedInputCorpus, EveryClassIsAClearErrorOrSkippedAndListedWithTheRestAsClean) {
  const std::vector<Mutation> corpus = Corpus();
  ASSERT_GE(corpus.size(), 40u);
  const fs::path root = testing::FreshDir("Corpus");
  std::map<std::string, fs::path> clean;  // by navigation mode
  for (const char* nav : {"auto", "solution"}) {
    clean[nav] = root / (std::string("clean_") + nav);
    testing::Ingest(testing::TinySurvey(), clean[nav], true, nav);
  }
  int errors = 0, completed = 0;
  for (size_t k = 0; k < corpus.size(); ++k) {
    const Mutation& c = corpus[k];
    SCOPED_TRACE(c.name);
    const fs::path m = testing::CopyTinyMission(fmt::format("Corpus/{:02d}", k));
    c.apply(m);
    const fs::path out = m.parent_path() / "out";
    if (c.outcome == Mutation::kError) {
      ++errors;
      testing::ExpectErrorAt([&] { testing::Ingest(m, out, true, c.navigation); }, PathIn(m, c.where), c.fragment);
      EXPECT_FALSE(fs::exists(out)) << "a refused ingest wrote " << out;
      continue;
    }
    ++completed;
    try {
      testing::Ingest(m, out, true, c.navigation);
    } catch (const Error& e) {
      ADD_FAILURE() << "damaged but usable, yet: " << e.what();
      continue;
    }
    const Workspace w(out);
    const std::string listed = SkipLists(w);
    const std::string where = PathIn(m, c.where);
    bool found = where.empty() && listed.find(c.fragment) != std::string::npos;
    for (size_t at = where.empty() ? std::string::npos : listed.find(where); at != std::string::npos && !found;
         at = listed.find(where, at + 1)) {
      const size_t eol = listed.find('\n', at);
      found = listed.substr(at, eol - at).find(c.fragment) != std::string::npos;
    }
    EXPECT_TRUE(found) << "expected '" << c.fragment << "' at " << where << " among the skips:\n" << listed;
    ExpectWithinSigmaOfClean(w, Workspace(clean[c.navigation]));
    testing::ExpectNoNonFinite(out);
  }
  EXPECT_GE(errors, 15);
  EXPECT_GE(completed, 25);
}

// The property itself sees a NaN: as a CSV field, in a binary PLY's
// vertices, in a float TIFF without nodata; and passes the finite ones.
TEST(DamagedInputCorpus, TheNoNonFinitePropertySeesNaNInTextPlyAndTiff) {
  const fs::path dir = testing::FreshDir("Corpus.Property");
  auto ply = [](const fs::path& path, float value) {
    std::ofstream out(path, std::ios::binary);
    out << "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
           "property uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
    const float xy[4] = {1.0f, 2.0f, 3.0f, value};
    for (int v = 0; v < 2; ++v) {
      out.write(reinterpret_cast<const char*>(&xy[2 * v]), 8);
      out.put(static_cast<char>(7));
    }
  };
  const cv::Mat finite(4, 4, CV_32F, cv::Scalar(1.5f));
  cv::Mat with_nan = finite.clone();
  with_nan.at<float>(2, 1) = NAN;
  for (const std::string kind : {"csv", "ply", "tif"}) {
    const fs::path good = dir / ("good_" + kind), bad = dir / ("bad_" + kind);
    fs::create_directories(good);
    fs::create_directories(bad);
    if (kind == "csv") {
      testing::WriteText(good, "a.csv", "t,x\n1,2.5\n2,\n");
      testing::WriteText(bad, "a.csv", "t,x\n1,2.5\n2,nan\n");
    } else if (kind == "ply") {
      ply(good / "a.ply", 4.0f);
      ply(bad / "a.ply", NAN);
    } else {
      ASSERT_TRUE(cv::imwrite((good / "a.tif").string(), finite));
      ASSERT_TRUE(cv::imwrite((bad / "a.tif").string(), with_nan));
    }
    testing::ExpectNoNonFinite(good);
    EXPECT_NONFATAL_FAILURE(testing::ExpectNoNonFinite(bad), "");
  }
}

}  // namespace
}  // namespace seamap
