// The products of the tiny simulated survey against its ground truth, stage
// after stage through the libraries: the DEM against the true seafloor (after
// the best horizontal shift: the survey's absolute position is only as good as
// its two USBL fixes), its completeness and sigma consistency; the report's
// difference to a reference DEM; the orthomosaic's coverage and agreement;
// the mesh's error, decimation and texture.
#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "seamap/core/error.h"
#include "seamap/dem/dem.h"
#include "seamap/dense/dense.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/geo/raster.h"
#include "seamap/mesh/mesh.h"
#include "seamap/ortho/ortho.h"
#include "seamap/report/report.h"
#include "support/test_support.h"
#include "support/tiny_stages.h"

namespace seamap {
namespace {

TEST(TinyProducts, DemOrthoMeshAndReportMatchTheTrueSeafloor) {
  const fs::path out = testing::TinyThrough("TinyProducts", "optimize");
  const DenseSummary d = RunDense(DenseOptions{}, Workspace(out));
  EXPECT_EQ(d.pairs, 35);
  EXPECT_EQ(d.chunks, 1);
  EXPECT_GT(d.mean_density, 0.85);
  const DemSummary s = RunDem(DemOptions{}, Workspace(out));
  EXPECT_EQ(s.epsg, 32755);
  EXPECT_NEAR(s.cell_size_m, 0.022, 0.003);  // 3 ground sampling distances at 2.2 m, f 300 px
  EvaluateOptions e;
  e.gt = (testing::TinySurvey() / "gt").string();
  e.products = Workspace(out).Products().dir.string();
  const nlohmann::json m = RunEvaluate(e)["dem"];
  // Measured: 14.6 mm RMS (5 mm for the small survey at f 600 px), median 7.6 mm.
  EXPECT_LT(m["aligned"]["rms_m"].get<double>(), 0.022) << m.dump(1);
  EXPECT_LT(m["aligned"]["median_abs_m"].get<double>(), 0.011) << m.dump(1);
  EXPECT_LT(std::abs(m["aligned"]["bias_m"].get<double>()), 0.005) << m.dump(1);
  // The whole survey is offset by its georeferencing error (about 1.2 m here).
  EXPECT_GT(m["raw"]["rms_m"].get<double>(), 0.05) << m.dump(1);
  const double ratio = m["aligned"]["rms_error_over_sigma"].get<double>();
  EXPECT_GT(ratio, 0.5) << m.dump(1);
  EXPECT_LT(ratio, 2.5) << m.dump(1);
  EXPECT_GT(m["completeness"]["fraction"].get<double>(), 0.95) << m.dump(1);
  // The rigid alignment sees a rotation about the vertical: against the truth
  // turned by 2 degrees (counter-clockwise, about its centre), its yaw is
  // 2 degrees more and its errors as before, while the shift alone is worse.
  const nlohmann::json& rigid = m["rigid_horizontal"];
  EXPECT_LE(rigid["errors"]["rms_m"].get<double>(), m["aligned"]["rms_m"].get<double>()) << m.dump(1);
  {
    const fs::path turned_gt = out / "turned_gt";
    fs::create_directories(turned_gt);
    for (const char* name : {"simulation.yaml", "trajectory.csv"}) {
      fs::copy_file(testing::TinySurvey() / "gt" / name, turned_gt / name, fs::copy_options::overwrite_existing);
    }
    const GeoRaster truth = ReadGeoTiff((testing::TinySurvey() / "gt" / "dem.tif").string());
    GeoRaster turned = truth;
    turned.bands[0] = truth.bands[0].clone();  // (cv::Mat copies share their pixels)
    const double angle = 2 * M_PI / 180, cx = truth.CellX(truth.Width() / 2), cy = truth.CellY(truth.Height() / 2);
    for (int r = 0; r < truth.Height(); ++r) {
      for (int c = 0; c < truth.Width(); ++c) {
        const double x = truth.CellX(c) - cx, y = truth.CellY(r) - cy;
        turned.bands[0].at<float>(r, c) = static_cast<float>(truth.Sample(
            0, cx + std::cos(angle) * x + std::sin(angle) * y, cy - std::sin(angle) * x + std::cos(angle) * y));
      }
    }
    WriteGeoTiff(turned, (turned_gt / "dem.tif").string());
    EvaluateOptions t = e;
    t.gt = turned_gt.string();
    const nlohmann::json tm = RunEvaluate(t)["dem"];
    EXPECT_NEAR(tm["rigid_horizontal"]["yaw_deg"].get<double>(), rigid["yaw_deg"].get<double>() + 2, 0.05)
        << tm.dump(1);
    EXPECT_LT(tm["rigid_horizontal"]["errors"]["rms_m"].get<double>(), 1.1 * rigid["errors"]["rms_m"].get<double>())
        << tm.dump(1);
    EXPECT_GT(tm["aligned"]["rms_m"].get<double>(), 1.5 * m["aligned"]["rms_m"].get<double>()) << tm.dump(1);
  }

  // The report's difference to a reference DEM: against the truth, the
  // unaligned error evaluate measures (at the overview's cells); against the
  // truth raised by 5 cm, 5 cm lower.
  auto reported = [&](const std::string& reference) {
    ReportOptions r;
    r.reference_dem = reference;
    RunReport(r, Workspace(out));
    const std::string html = ReadTextFile(Workspace(out).Products().Report());
    std::smatch match;
    EXPECT_TRUE(std::regex_search(html, match, std::regex(R"(median ([-+0-9.]+) m, RMS ([0-9.]+) m)"))) << reference;
    return std::pair{std::stod(match[1]), std::stod(match[2])};
  };
  const fs::path truth = testing::TinySurvey() / "gt" / "dem.tif";
  const auto [median, rms] = reported(truth.string());
  EXPECT_NEAR(rms, m["raw"]["rms_m"].get<double>(), 0.2 * m["raw"]["rms_m"].get<double>()) << m.dump(1);
  GeoRaster raised = ReadGeoTiff(truth.string());
  raised.bands[0] += 0.05;
  const fs::path raised_path = out / "raised_truth.tif";
  WriteGeoTiff(raised, raised_path.string());
  EXPECT_NEAR(reported(raised_path.string()).first, median - 0.05, 0.001);
  ReportOptions missing;
  missing.reference_dem = (out / "none.tif").string();
  EXPECT_THROW(RunReport(missing, Workspace(out)), IoError);

  // The orthomosaic covers the DEM; where two images see a cell they agree
  // (measured: 8.1 grey levels, median), less so over a DEM 30 cm off (11.5).
  const OrthoSummary o = RunOrtho(OrthoOptions{}, Workspace(out));
  EXPECT_GT(o.coverage, 0.99);
  EXPECT_LT(o.view_disagreement, 12.0);
  const GeoRaster ortho = ReadGeoTiff(Workspace(out).Products().Ortho().string());
  ASSERT_EQ(ortho.bands.size(), 4u);
  EXPECT_EQ(ortho.band_names[0], "red");
  EXPECT_EQ(ortho.epsg, 32755);

  // The terrain mesh from the DEM: close to the true seafloor (aligned by
  // the DEM's shift), many times fewer faces than the grid's.
  const MeshSummary mesh = RunMesh(MeshOptions{}, Workspace(out));
  EXPECT_GT(mesh.full_faces, 5 * mesh.faces) << mesh.faces;  // measured: 7.7x
  const nlohmann::json mm = RunEvaluate(e)["mesh"];
  EXPECT_LT(mm["aligned"]["rms_m"].get<double>(), 1.2 * m["aligned"]["rms_m"].get<double>()) << mm.dump(1);
  EXPECT_LT(std::abs(mm["aligned"]["bias_m"].get<double>()), 0.005) << mm.dump(1);
  // Textured from the images: nearly every face, seams levelled.
  EXPECT_GE(mm["texture"]["textured_fraction"].get<double>(), 0.98) << mm.dump(1);
  EXPECT_EQ(mm["texture"]["textured_faces"].get<long>(), mesh.textured_faces);
  EXPECT_LT(mesh.seam_step_levelled, 0.7 * mesh.seam_step_raw) << mesh.seam_step_raw;

  GeoRaster dem = ReadGeoTiff(Workspace(out).Products().Dem().string());
  dem.bands[0] -= 0.3;
  WriteGeoTiff(dem, Workspace(out).Products().Dem().string());
  const OrthoSummary off = RunOrtho(OrthoOptions{}, Workspace(out));
  EXPECT_GT(off.view_disagreement, 1.3 * o.view_disagreement) << o.view_disagreement;
}

}  // namespace
}  // namespace seamap
