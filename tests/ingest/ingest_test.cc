// `seamap ingest` on the tiny simulated survey: priors against the navigation
// and ground truth, every validation error path, and atomic output.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/ingest/ingest.h"
#include "seamap/report/report.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

using testing::FreshDir;
using testing::Ingest;
using testing::TinySurvey;

fs::path CopyMission(const std::string& name) { return testing::CopyTinyMission(name); }
using testing::ReadLines;
using testing::WriteLines;
std::vector<std::string> Lines(const fs::path& p) { return ReadLines(p); }

// Ingest --strict must fail naming `file` (and `line` when > 0) with `fragment`, and leave OUT absent.
void ExpectRejected(const fs::path& mission, const fs::path& file, long line, const std::string& fragment,
                    const std::string& navigation = "auto") {
  const fs::path out = mission.parent_path() / "out";
  testing::ExpectErrorAt([&] { Ingest(mission, out, true, navigation, true, /*strict=*/true); },
                         line > 0 ? testing::At(file, line) : file.string(), fragment);
  EXPECT_FALSE(fs::exists(out)) << "partial output left behind";
}

TEST(Ingest, TinyMissionPriorsFollowNavigationAndStayHonest) {
  const fs::path out = FreshDir("Ingest.Tiny") / "out";
  const IngestSummary s = Ingest(TinySurvey(), out, /*use_fixes=*/false);
  const Workspace ws(out);
  const auto pairs = ReadImageList(ws.Ingest().Images().string());
  const auto priors = ReadPosePriors(ws.Ingest().PosePriors().string());
  const auto truth = ReadTrajectoryCsv((TinySurvey() / "gt" / "trajectory.csv").string());
  ASSERT_EQ(s.num_pairs, static_cast<int>(truth.size()));
  ASSERT_EQ(priors.size(), truth.size());
  ASSERT_EQ(pairs.size(), truth.size());
  EXPECT_TRUE(fs::exists(pairs[3].left));
  const MissionInfo info = ReadMissionInfo(ws.Ingest().MissionInfo().string());
  EXPECT_EQ(info.utm.Epsg(), 32755);
  EXPECT_TRUE(info.georeferenced);
  const RigFile rig = ReadRigFile(ws.Ingest().Rig().string());
  EXPECT_NEAR(rig.stereo.BaselineM(), 0.1, 0.002);
  EXPECT_NEAR(rig.vehicle_from_camera.translation.x(), 0.5, 1e-12);

  double previous_sigma = 0;
  for (size_t i = 0; i < priors.size(); ++i) {
    EXPECT_DOUBLE_EQ(priors[i].time_s, truth[i].time_s);
    // Depth, roll and pitch stay tight and accurate; heading within its sigma.
    EXPECT_NEAR(priors[i].position_ned_m.z(), truth[i].position_ned_m.z(), 0.06);
    EXPECT_NEAR(priors[i].rpy_rad.x(), truth[i].rpy_rad.x(), 0.006);
    EXPECT_NEAR(std::sqrt(priors[i].covariance(2, 2)), 0.02, 1e-12);
    // Without fixes the horizontal sigma never drops below the start's (1 m);
    // it need not grow monotonically: the compass deviation's error partly
    // cancels on reciprocal lines, and the filter knows it.
    const double sigma = std::sqrt(priors[i].covariance(0, 0));
    EXPECT_GE(sigma, 1.0 - 1e-9);
    if (i == 0) previous_sigma = sigma;
    const double error = (priors[i].position_ned_m - truth[i].position_ned_m).head<2>().norm();
    EXPECT_LT(error, 3.0 * sigma) << "pair " << i;
  }
  EXPECT_GT(std::sqrt(priors.back().covariance(0, 0)), previous_sigma);
  // Products: one trajectory row per pair, camera pose = vehicle pose * mount.
  const auto product = ReadTrajectoryCsv(ws.Products().TrajectoryNavigationCsv().string());
  ASSERT_EQ(product.size(), priors.size());
  const Rigid3 expected = priors[5].WorldFromVehicle() * rig.vehicle_from_camera;
  EXPECT_LT((product[5].world_from_camera.translation - expected.translation).norm(), 1e-5);
  EXPECT_TRUE(product[5].has_geodetic);
  EXPECT_TRUE(fs::exists(ws.Products().TrajectoryNavigationGeojson()));
  EXPECT_TRUE(fs::exists(ws.Ingest().Manifest()));
}

TEST(Ingest, FixesShrinkTheHorizontalSigma) {
  const fs::path out = FreshDir("Ingest.Fixes") / "out";
  const IngestSummary s = Ingest(TinySurvey(), out);
  EXPECT_GT(s.num_fixes_used, 0);
  const auto priors = ReadPosePriors(Workspace(out).Ingest().PosePriors().string());
  int drops = 0;
  for (size_t i = 1; i < priors.size(); ++i) drops += priors[i].covariance(0, 0) < priors[i - 1].covariance(0, 0);
  EXPECT_GE(drops, 1);
}

TEST(Ingest, RerunReplacesAndFailureKeepsThePreviousOutput) {
  const fs::path mission = CopyMission("Ingest.Rerun");
  const fs::path out = mission.parent_path() / "out";
  Ingest(mission, out);
  const std::string before = ReadTextFile(Workspace(out).Ingest().PosePriors());
  Ingest(mission, out);  // a rerun replaces cleanly
  EXPECT_EQ(ReadTextFile(Workspace(out).Ingest().PosePriors()), before);
  fs::remove(mission / "images" / "pair00003_right.png");
  EXPECT_THROW(Ingest(mission, out, true, "auto", true, /*strict=*/true), InputError);
  EXPECT_EQ(ReadTextFile(Workspace(out).Ingest().PosePriors()), before);
  for (const auto& e : fs::directory_iterator(Workspace(out).WorkDir())) {
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  }
}

// Every file the mission names resolves inside the mission folder (symlinks
// included) unless ingest.outside_root allows a folder; only regular files are
// read, so a FIFO or a device named as a log is refused instead of hanging.
TEST(Ingest, PathsStayInsideTheMissionAndAreRegularFiles) {
  auto ingest = [](const fs::path& m, const std::string& outside_root = "") {
    IngestOptions o;
    o.mission = m.string();
    o.outside_root = outside_root;
    return RunIngest(o, Workspace(m.parent_path() / "out"));
  };
  auto replace = [](const fs::path& file, const std::string& from, const std::string& to) {
    std::string text = ReadTextFile(file);
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    std::ofstream(file) << text;
  };
  {
    // An index row with '..': outside, unless its folder is the outside root.
    const fs::path m = CopyMission("Ingest.DotDot");
    fs::copy_file(m / "images" / "pair00003_left.png", m.parent_path() / "elsewhere.png");
    replace(m / "images" / "index.csv", "pair00003_left.png", "../../elsewhere.png");
    testing::ExpectErrorAt([&] { ingest(m); }, (m / "images" / "index.csv").string() + ":5",
                           "outside the mission folder");
    EXPECT_FALSE(fs::exists(m.parent_path() / "out"));
    EXPECT_NO_THROW(ingest(m, m.parent_path().string()));
  }
  {
    // A symlink inside the mission that leaves it.
    const fs::path m = CopyMission("Ingest.Symlink");
    fs::rename(m / "nav" / "raw" / "depth.csv", m.parent_path() / "depth.csv");
    fs::create_symlink(m.parent_path() / "depth.csv", m / "nav" / "raw" / "depth.csv");
    testing::ExpectErrorAt([&] { ingest(m); }, (m / "mission.yaml").string() + ":14", "symlink leaving it");
  }
  {
    // A FIFO named as a log: refused at once (reading it would block forever).
    const fs::path m = CopyMission("Ingest.Fifo");
    fs::remove(m / "nav" / "raw" / "depth.csv");
    ASSERT_EQ(mkfifo((m / "nav" / "raw" / "depth.csv").c_str(), 0644), 0);
    testing::ExpectErrorAt([&] { ingest(m); }, (m / "nav" / "raw" / "depth.csv").string(), "not a regular file");
  }
  {
    // /dev/zero: outside the mission; allowed as a root, still not a regular file.
    const fs::path m = CopyMission("Ingest.DevZero");
    replace(m / "mission.yaml", "path: nav/raw/depth.csv", "path: /dev/zero");
    testing::ExpectErrorAt([&] { ingest(m); }, (m / "mission.yaml").string() + ":14", "outside the mission folder");
    testing::ExpectErrorAt([&] { ingest(m, "/dev"); }, "/dev/zero", "not a regular file");
  }
}

TEST(Ingest, RejectsMissingUnreadableAndWrongSizeImages) {
  {
    const fs::path m = CopyMission("Ingest.MissingImage");
    fs::remove(m / "images" / "pair00004_left.png");
    // index.csv: header on line 1, pair 4 on line 6.
    ExpectRejected(m, m / "images" / "pair00004_left.png", 0,
                   "image missing (listed at " + (m / "images" / "index.csv").string() + ":6)");
  }
  {
    const fs::path m = CopyMission("Ingest.Unreadable");
    fs::remove(m / "images" / "pair00002_right.png");
    std::ofstream(m / "images" / "pair00002_right.png") << "not an image";
    ExpectRejected(m, m / "images" / "pair00002_right.png", 0, "unreadable image");
  }
  {
    const fs::path m = CopyMission("Ingest.WrongSize");
    fs::remove(m / "images" / "pair00001_left.png");
    cv::imwrite((m / "images" / "pair00001_left.png").string(), cv::Mat(100, 120, CV_8UC1, cv::Scalar(9)));
    ExpectRejected(m, m / "images" / "pair00001_left.png", 0, "image is 120x100, the calibration expects 320x240");
  }
  // Decoded whole: a PNG cut to half, or with 8 bytes overwritten mid-file,
  // has a valid header but does not decode.
  for (const bool cut : {true, false}) {
    const fs::path m = CopyMission(cut ? "Ingest.Truncated" : "Ingest.Corrupted");
    const fs::path p = m / "images" / "pair00003_right.png";
    std::string bytes = ReadTextFile(p);
    if (cut)
      bytes.resize(bytes.size() / 2);
    else
      bytes.replace(bytes.size() / 2, 8, std::string(8, '\xa5'));
    std::ofstream(p, std::ios::binary) << bytes;
    ExpectRejected(m, p, 0, "the image does not decode (truncated or corrupted)");
  }
  {
    const fs::path m = CopyMission("Ingest.Float");
    const fs::path p = m / "images" / "pair00002_left.png";
    const cv::Mat grey = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    cv::Mat f;
    grey.convertTo(f, CV_32F);
    fs::remove(p);
    const fs::path tif = m / "images" / "pair00002_left.tif";
    cv::imwrite(tif.string(), f);
    fs::rename(tif, p);  // a float TIFF under the listed name
    ExpectRejected(m, p, 0, "Float32 pixels: expected 8- or 16-bit unsigned integers");
  }
  {
    const fs::path m = CopyMission("Ingest.SamePicture");
    fs::copy_file(m / "images" / "pair00005_left.png", m / "images" / "pair00005_right.png",
                  fs::copy_options::overwrite_existing);
    ExpectRejected(m, m / "images" / "pair00005_right.png", 0, "the right image is the same picture as the left");
  }
  {
    // Calibration for another camera: every image then has the wrong size.
    const fs::path m = CopyMission("Ingest.CalibrationMismatch");
    auto lines = Lines(m / "calib" / "stereo.yaml");
    for (auto& l : lines) {
      if (l.rfind("image_width:", 0) == 0) l = "image_width: 640";
    }
    WriteLines(m / "calib" / "stereo.yaml", lines);
    ExpectRejected(m, m / "images" / "pair00000_left.png", 0, "the calibration expects 640x240");
  }
}

// Damaged but usable data completes ingest: the pairs with a bad image are
// left out (listed with why, the rest renumbered), bad records of the logged
// solution are skipped and listed, and the priors of the pairs kept are those
// of the undamaged survey. --strict stops at the first; damage that touches
// more pairs than ingest.max_skipped_images allows stops ingest.
TEST(Ingest, DamagedButUsableDataIsSkippedListedAndTheRestIsAsClean) {
  const fs::path m = CopyMission("Ingest.Damaged");
  const fs::path images = m / "images";
  {
    std::string bytes = ReadTextFile(images / "pair00003_right.png");  // truncated
    bytes.resize(bytes.size() / 2);
    std::ofstream(images / "pair00003_right.png", std::ios::binary) << bytes;
  }
  const cv::Mat like = cv::imread((images / "pair00010_left.png").string(), cv::IMREAD_UNCHANGED);
  cv::imwrite((images / "pair00010_left.png").string(),
              cv::Mat(like.size(), like.type(), cv::Scalar::all(3)));  // black
  cv::Mat noise(like.size(), like.type());
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::imwrite((images / "pair00020_right.png").string(), noise);  // not the left's scene
  std::vector<std::string> nav = Lines(m / "nav" / "nav.csv");
  nav[40] = testing::WithCsvField(nav[40], 7, "");  // no heading
  // A one-record position jump of one degree of latitude (111 km).
  nav[80] = testing::WithCsvField(nav[80], 1, fmt::format("{:.10f}", std::stod(SplitCsvLine(nav[80])[1]) + 1.0));
  WriteLines(m / "nav" / "nav.csv", nav);

  const fs::path dir = m.parent_path();
  const IngestSummary damaged = Ingest(m, dir / "damaged", true, "solution");
  Ingest(TinySurvey(), dir / "clean", true, "solution");
  const Workspace dw(dir / "damaged"), cw(dir / "clean");
  const std::vector<ImagePair> clean_pairs = ReadImageList(cw.Ingest().Images().string());
  const std::vector<ImagePair> kept = ReadImageList(dw.Ingest().Images().string());
  ASSERT_EQ(damaged.num_pairs, static_cast<int>(clean_pairs.size()) - 3);
  ASSERT_EQ(kept.size(), clean_pairs.size() - 3);
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_EQ(kept[i].index, static_cast<int>(i));
    for (const char* gone : {"pair00003_", "pair00010_", "pair00020_"}) {
      EXPECT_EQ(kept[i].left.find(gone), std::string::npos) << kept[i].left;
    }
  }
  const std::vector<SkippedPair> skipped = ReadSkippedPairs(dw.Ingest().SkippedImages().string());
  ASSERT_EQ(skipped.size(), 3u);
  const std::string index = (images / "index.csv").string();
  EXPECT_EQ(skipped[0].source, index);
  EXPECT_EQ(skipped[0].line, 5);
  EXPECT_NE(skipped[0].why.find("does not decode"), std::string::npos) << skipped[0].why;
  EXPECT_NE(skipped[1].why.find("blank frame"), std::string::npos) << skipped[1].why;
  EXPECT_EQ(skipped[1].image, (images / "pair00010_left.png").string());
  EXPECT_NE(skipped[2].why.find("the pair does not match"), std::string::npos) << skipped[2].why;
  EXPECT_TRUE(skipped[2].north_east_m.has_value());

  // The navigation records: skipped and listed, with why.
  const nlohmann::json d = nlohmann::json::parse(ReadTextFile(dw.Ingest().NavDiagnostics()));
  std::string listed;
  for (const auto& s : d["sensors"]) {
    for (const auto& k : s["skipped"])
      listed += k["where"].get<std::string>() + ": " + k["why"].get<std::string>() + "\n";
  }
  const std::string navcsv = (m / "nav" / "nav.csv").string();
  EXPECT_NE(listed.find(navcsv + ":41: column 'heading_rad'"), std::string::npos) << listed;
  EXPECT_NE(listed.find(navcsv + ":81: position jumps"), std::string::npos) << listed;

  // The pairs kept have the undamaged survey's priors.
  const auto priors = ReadPosePriors(dw.Ingest().PosePriors().string());
  const auto clean_priors = ReadPosePriors(cw.Ingest().PosePriors().string());
  size_t c = 0;
  for (size_t i = 0; i < kept.size(); ++i) {
    while (c < clean_pairs.size() && fs::path(clean_pairs[c].left).filename() != fs::path(kept[i].left).filename()) ++c;
    ASSERT_LT(c, clean_pairs.size()) << kept[i].left;
    EXPECT_LT((priors[i].position_ned_m - clean_priors[c].position_ned_m).norm(), 0.05) << kept[i].left;
    EXPECT_LT((priors[i].rpy_rad - clean_priors[c].rpy_rad).norm(), 0.01) << kept[i].left;
  }

  // The report lists both, and marks the skipped pairs on the plan view.
  RunReport(ReportOptions{}, dw);
  const std::string html = ReadTextFile(dw.Products().Report());
  EXPECT_NE(html.find("<h3>Skipped image pairs</h3>"), std::string::npos);
  EXPECT_NE(html.find(index + ":12</td><td>1714521613.037</td><td>" + (images / "pair00010_left.png").string()),
            std::string::npos);
  EXPECT_NE(html.find("skipped pairs (bad image)"), std::string::npos);
  EXPECT_NE(html.find(navcsv + ":81</td><td>position jumps"), std::string::npos);

  // --strict: the first bad image stops ingest; too much damage does too.
  testing::ExpectErrorAt([&] { Ingest(m, dir / "strict", true, "solution", true, /*strict=*/true); }, navcsv + ":41",
                         "column 'heading_rad': expected a number, found an empty field");
  testing::ExpectErrorAt([&] { Ingest(m, dir / "strict", true, "auto", true, /*strict=*/true); },
                         (images / "pair00003_right.png").string(), "(ingest.on_bad_image: fail)");
  EXPECT_FALSE(fs::exists(dir / "strict"));
  fs::copy_file(images / "pair00005_left.png", images / "pair00005_right.png", fs::copy_options::overwrite_existing);
  testing::ExpectErrorAt([&] { Ingest(m, dir / "widespread", true, "solution"); },
                         (images / "pair00003_right.png").string(),
                         "(4 of 35 pairs have a bad image, more than ingest.max_skipped_images 10 % allows");
  EXPECT_FALSE(fs::exists(dir / "widespread"));
}

// A pair whose left and right images are exchanged: its disparities are negative.
TEST(Ingest, ASwappedPairIsNamed) {
  const fs::path m = CopyMission("Ingest.Swapped");
  const fs::path images = m / "images";
  fs::rename(images / "pair00007_left.png", images / "tmp.png");
  fs::rename(images / "pair00007_right.png", images / "pair00007_left.png");
  fs::rename(images / "tmp.png", images / "pair00007_right.png");
  ExpectRejected(m, images / "pair00007_right.png", 0, "the pair is swapped");
}

TEST(Ingest, RejectsBadNavigationAndTimes) {
  {
    const fs::path m = CopyMission("Ingest.NonMonotonic");
    auto lines = Lines(m / "nav" / "nav.csv");
    std::swap(lines[10], lines[11]);
    WriteLines(m / "nav" / "nav.csv", lines);
    ExpectRejected(m, m / "nav" / "nav.csv", 12, "is before the previous record", "solution");
  }
  {
    const fs::path m = CopyMission("Ingest.NaN");
    auto lines = Lines(m / "nav" / "nav.csv");
    lines[20] = testing::WithCsvField(lines[20], 1, "nan");
    WriteLines(m / "nav" / "nav.csv", lines);
    ExpectRejected(m, m / "nav" / "nav.csv", 21, "latitude_deg': expected a finite number", "solution");
  }
  {
    const fs::path m = CopyMission("Ingest.MissingColumn");
    auto lines = Lines(m / "nav" / "nav.csv");
    lines[0].replace(lines[0].find("pitch_rad"), 9, "pitch_deg");
    WriteLines(m / "nav" / "nav.csv", lines);
    ExpectRejected(m, m / "nav" / "nav.csv", 1, "missing required column 'pitch_rad'", "solution");
  }
  {
    const fs::path m = CopyMission("Ingest.OutsideSpan");
    auto lines = Lines(m / "images" / "index.csv");
    const std::string last = lines.back();
    lines.push_back("1914521600.000000,extra_l.png,extra_r.png");
    WriteLines(m / "images" / "index.csv", lines);
    ExpectRejected(m, m / "images" / "index.csv", static_cast<long>(lines.size()), "is outside the navigation span",
                   "solution");
    // From the raw logs: the DVL log does not cover the images.
    ExpectRejected(m, m / "nav" / "raw" / "dvl.pd0", 0, "but the images need");
  }
  {
    const fs::path m = CopyMission("Ingest.DuplicateTime");
    auto lines = Lines(m / "images" / "index.csv");
    lines[3] = lines[2].substr(0, lines[2].find(',')) + ",x_l.png,x_r.png";
    WriteLines(m / "images" / "index.csv", lines);
    ExpectRejected(m, m / "images" / "index.csv", 4, "duplicate time_s");
  }
  {
    const fs::path m = CopyMission("Ingest.NotAMission");
    fs::remove(m / "mission.yaml");
    ExpectRejected(m, m, 0, "expected mission.yaml");
  }
}

TEST(Ingest, AcfrLayoutOfTheSameSurveyGivesTheSameCameraPoses) {
  const fs::path dir = FreshDir("Ingest.Acfr");
  const fs::path acfr = dir / "acfr";
  fs::create_directories(acfr / "calib");
  fs::copy(TinySurvey() / "stereo_pose_est.data", acfr / "stereo_pose_est.data");
  fs::copy(TinySurvey() / "calib" / "stereo.yaml", acfr / "calib" / "stereo.yaml");
  fs::create_directory_symlink(TinySurvey() / "images", acfr / "images");
  IngestOptions o;
  o.mission = acfr.string();
  const IngestSummary s = RunIngest(o, Workspace(dir / "out_acfr"));
  EXPECT_EQ(s.source, MissionSource::kAcfr);
  Ingest(TinySurvey(), dir / "out_mission", /*use_fixes=*/false, "solution");
  const auto a = ReadTrajectoryCsv(Workspace(dir / "out_acfr").Products().TrajectoryNavigationCsv().string());
  const auto b = ReadTrajectoryCsv(Workspace(dir / "out_mission").Products().TrajectoryNavigationCsv().string());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((a[i].world_from_camera.translation - b[i].world_from_camera.translation).norm(), 1e-3) << i;
    EXPECT_LT(RotationAngleBetween(a[i].world_from_camera.rotation, b[i].world_from_camera.rotation), 1e-5) << i;
  }
}

}  // namespace
}  // namespace seamap
