// `seamap report` on the tiny survey: a self-contained page with the mission
// summary, plots, stages and provenance; a product manifest whose sizes and
// checksums are those of the files; a screenshot in headless Chromium.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <regex>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "seamap/core/error.h"
#include "seamap/ingest/ingest.h"
#include "seamap/odometry/odometry.h"
#include "seamap/loops/loops.h"
#include "seamap/optimize/optimize.h"
#include "seamap/report/report.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

TEST(Report, SelfContainedPageWithSummaryPlotsAndProvenance) {
  const fs::path out = testing::TinyThrough("Report.Page", "ingest");
  const ReportSummary s = RunReport(ReportOptions{}, Workspace(out));
  EXPECT_EQ(s.num_products, 3);  // trajectory_navigation.csv, trajectory_navigation.geojson, report.html
  const std::string html = ReadTextFile(Workspace(out).Products().Report());
  for (const char* needle : {"seamap-sim-tiny-seed7", "<h2>Mission</h2>", "<h2>Trajectory</h2>", "<h2>Stages</h2>",
                             "<h2>Provenance</h2>", "EPSG:32755", "image pairs</th><td>35<", "Plan view",
                             "fixes (accepted)", "navigation prior", "mission.yaml", "<h2>Navigation</h2>",
                             "Solution vs fixes: north", "Fix innovations (2 fixes", "expected (chi, 2 dof)",
                             "<td>dvl</td><td>pd0</td>", "compass deviation"}) {
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  }
  EXPECT_EQ(std::count(html.begin(), html.end(), '<') > 100, true);
  EXPECT_GE(std::regex_search(html, std::regex("<svg[^>]*>")), true);
  // Self-contained: no external scripts, styles or images.
  EXPECT_FALSE(std::regex_search(html, std::regex(R"((src|href)\s*=\s*"(https?:)?//)"))) << "external resource";
}

// A fix far off (rejected by the gate) does not set the plan view's extent:
// the view stays on the survey, and the legend counts the fix outside it.
TEST(Report, AFarRejectedFixDoesNotShrinkThePlanView) {
  const fs::path mission = testing::CopyTinyMission("Report.FarFix");
  std::vector<std::string> fixes = testing::ReadLines(mission / "nav" / "usbl.csv");
  fixes[1] = testing::WithCsvField(fixes[1], 1, "-43.0672883453");  // 556 m north
  testing::WriteLines(mission / "nav" / "usbl.csv", fixes);
  const fs::path out = mission.parent_path() / "out";
  testing::Ingest(mission, out);
  RunReport(ReportOptions{}, Workspace(out));
  const std::string html = ReadTextFile(Workspace(out).Products().Report());
  EXPECT_NE(html.find("fixes (rejected) (1 outside the view)"), std::string::npos);
  // The plan view's north ticks (its first plot) stay within the survey's 30 m or so.
  const size_t plan = html.find("Plan view"), end = html.find("</svg>", plan);
  ASSERT_NE(plan, std::string::npos);
  const std::string svg = html.substr(plan, end - plan);
  const std::regex tick(R"(text-anchor="end">(-?[\d.]+)<)");
  int ticks = 0;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), tick); it != std::sregex_iterator(); ++it, ++ticks) {
    EXPECT_LT(std::abs(std::stod((*it)[1].str())), 100.0) << "a north tick of the plan view";
  }
  EXPECT_GT(ticks, 2);
}

TEST(Report, ProductManifestMatchesTheFiles) {
  const fs::path out = testing::TinyThrough("Report.Manifest", "ingest");
  RunReport(ReportOptions{}, Workspace(out));
  const ProductFiles products = Workspace(out).Products();
  const auto j = nlohmann::json::parse(ReadTextFile(products.Manifest()));
  ASSERT_EQ(j["products"].size(), 3u);
  for (const auto& p : j["products"]) {
    const fs::path file = products.dir / p["path"].get<std::string>();
    ASSERT_TRUE(fs::exists(file)) << file;
    EXPECT_EQ(p["bytes"].get<uintmax_t>(), fs::file_size(file));
    EXPECT_EQ(p["fnv1a64"].get<std::string>(), FileChecksum(file));
  }
  EXPECT_EQ(j["products"][2]["path"], "trajectory_navigation.geojson");
  EXPECT_EQ(j["products"][2]["crs"], "EPSG:4326");
}

TEST(Report, LoopAndPoseGraphSectionsWhenTheStagesHaveRun) {
  const fs::path out = testing::TinyThrough("Report.Loops", "ingest");
  RunOdometry(OdometryOptions{}, Workspace(out));
  RunLoops(LoopOptions{}, Workspace(out));
  RunOptimize(OptimizeOptions{}, Workspace(out));
  const ReportSummary s = RunReport(ReportOptions{}, Workspace(out));
  // + trajectory_odometry.csv, loops.csv, graph.g2o, trajectory.csv and .geojson, sparse_points.ply and
  // .georef.json, and the three files of sparse/ (the manifest lists the product folders' files too)
  EXPECT_EQ(s.num_products, 13);
  const auto listed = nlohmann::json::parse(ReadTextFile(Workspace(out).Products().Manifest()))["products"];
  EXPECT_TRUE(std::any_of(listed.begin(), listed.end(), [](const nlohmann::json& p) { return p["path"] == "sparse/points3D.txt"; }));
  const std::string html = ReadTextFile(Workspace(out).Products().Report());
  for (const char* needle : {"<h2>Loop closures</h2>", "loop closures (accepted)", "optimised trajectory",
                             "<h2>Pose graph</h2>", "<th>loop reprojection</th>", "<th>reprojection</th>", "Reprojection errors", "2-sigma (north, east)",
                             "<h3>loops</h3>", "<h3>optimize</h3>"}) {
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  }
  EXPECT_EQ(html.find("verification_s"), std::string::npos) << "times vary between runs: not in the report";
}

TEST(Report, MissingIngestOutputsAreNamed) {
  const fs::path out = testing::FreshDir("Report.Missing") / "out";
  testing::ExpectErrorAt([&] { RunReport(ReportOptions{}, Workspace(out)); },
                         Workspace(out).Ingest().MissionInfo().string(), "cannot open");
}

TEST(Report, OpensInHeadlessChromium) {
  const fs::path out = testing::TinyThrough("Report.Chromium", "ingest");
  RunReport(ReportOptions{}, Workspace(out));
  const fs::path png = out / "report.png";
  std::string log;
  // HOME set explicitly: CI may run without one, and Chromium writes below it.
  const std::string cmd = "HOME=" + out.string() + " chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                          "--disable-background-networking --disable-component-update --disable-sync "
                          "--user-data-dir=" + (out / "chromium-profile").string() +
                          " --window-size=1000,1600 --screenshot=" + png.string() + " file://" +
                          Workspace(out).Products().Report().string();
  ASSERT_EQ(testing::RunCommand(cmd, &log), 0) << log;
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(image.empty()) << log;
  EXPECT_EQ(image.cols, 1000);
  // Not blank: a real share of the page is ink (text, axes, tracks).
  const double ink = cv::countNonZero(image < 200) / static_cast<double>(image.total());
  EXPECT_GT(ink, 0.01) << "the rendered report looks blank";
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  EXPECT_GT(stddev[0], 10.0);
}

}  // namespace
}  // namespace seamap

namespace seamap {
namespace {

TEST(Report, VisualOdometrySectionWhenTheStageHasRun) {
  const fs::path out = testing::TinyThrough("Report.Odometry", "ingest");
  RunOdometry(OdometryOptions{}, Workspace(out));
  const ReportSummary s = RunReport(ReportOptions{}, Workspace(out));
  EXPECT_EQ(s.num_products, 4);  // + trajectory_odometry.csv
  const std::string html = ReadTextFile(Workspace(out).Products().Report());
  for (const char* needle : {"<h2>Visual odometry</h2>", "Odometry inliers per edge", "visual odometry alone",
                             "Odometry alone vs the navigation prior", "<h3>odometry</h3>", "edges_ok"}) {
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  }
}

}  // namespace
}  // namespace seamap
