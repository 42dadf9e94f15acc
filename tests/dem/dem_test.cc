// seamap dem on constructed clouds: planar and sloped seafloors with exact
// expected DEMs, the estimators, each fusion policy, the filters, the
// traversability classes, the GeoTIFF read back with GDAL, tiling that
// gives the same DEM as no tiling, and bad input.
#include <cmath>
#include <functional>
#include <random>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "grid.h"
#include "seamap/core/error.h"
#include "seamap/dem/dem.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/geo/raster.h"
#include "support/test_support.h"

namespace seamap {
namespace {

constexpr int kEpsg = 32755;
// A survey area in UTM 55S: 2 m x 1 m from (x0, y0), cells of 2 cm.
constexpr double kX0 = 576100.0, kY0 = 5230200.0, kCell = 0.02;

double Plane(double x, double y) { return -30.0 + 0.1 * (x - kX0) - 0.05 * (y - kY0); }

// A workspace with a georeferenced mission and one dense chunk holding `cloud`.
fs::path MakeWorkspace(const std::string& name, const DenseCloud& cloud, bool georeferenced = true) {
  const fs::path out = testing::FreshDir(name) / "out";
  const Workspace w(out);
  w.CreateDirectories();
  fs::create_directories(w.Ingest().dir);
  fs::create_directories(w.Dense().dir);
  MissionInfo info;
  info.name = "constructed";
  info.georeferenced = georeferenced;
  info.origin = {-43.0723, 147.9455, 0.0};
  info.utm = UtmZoneOf(info.origin.latitude_deg, info.origin.longitude_deg);
  WriteMissionInfo(info, w.Ingest().MissionInfo().string());
  const nlohmann::json sidecar = {{"epsg", kEpsg}, {"crs", "EPSG:32755"}, {"pairs", {{{"pair", 0}, {"gsd_m", kCell / 3}}}}};
  WriteDenseCloud(cloud, sidecar, w.Dense().Cloud(0).string(), w.Dense().CloudInfo(0).string());
  StageManifest m;
  m.stage = "dense";
  m.summary = {{"chunks", 1}};
  WriteStageManifest(m, w.Dense().Manifest());
  return out;
}

// Four points per cell, symmetric about its centre (their mean lies on a
// plane at the centre), over `cols` x `rows` cells; `height` gives z.
DenseCloud GridCloud(int cols, int rows, const std::function<double(double, double)>& height, float sigma = 0.01f,
                     int pair = 0) {
  DenseCloud c;
  c.offset_m = Eigen::Vector3d(576000, 5230000, 0);
  for (int r = 0; r < rows; ++r) {
    for (int col = 0; col < cols; ++col) {
      const double cx = kX0 + (col + 0.5) * kCell, cy = kY0 + (r + 0.5) * kCell;
      for (const auto& [dx, dy] : {std::pair{-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}}) {
        const double x = cx + dx * kCell, y = cy + dy * kCell;
        c.xyz.emplace_back(static_cast<float>(x - c.offset_m.x()), static_cast<float>(y - c.offset_m.y()),
                           static_cast<float>(height(x, y)));
        c.rgb.push_back({100, 100, 100});
        c.sigma_m.push_back(sigma);
        c.sigma_pose_m.push_back(0.f);
        c.pair.push_back(pair);
      }
    }
  }
  return c;
}

// The cloud without the points where `drop` (x, y from the area's corner, m) holds.
DenseCloud Without(const DenseCloud& c, const std::function<bool(double, double)>& drop) {
  DenseCloud out;
  out.offset_m = c.offset_m;
  for (size_t i = 0; i < c.size(); ++i) {
    if (drop(c.xyz[i].x() + c.offset_m.x() - kX0, c.xyz[i].y() + c.offset_m.y() - kY0)) continue;
    out.xyz.push_back(c.xyz[i]);
    out.rgb.push_back(c.rgb[i]);
    out.sigma_m.push_back(c.sigma_m[i]);
    out.sigma_pose_m.push_back(c.sigma_pose_m[i]);
    out.pair.push_back(c.pair[i]);
  }
  return out;
}

DemOptions Options() {
  DemOptions o;
  o.cell_size_m = kCell;
  return o;
}

GeoRaster Dem(const fs::path& out) { return ReadGeoTiff(Workspace(out).Products().Dem().string()); }

TEST(Dem, SlopedSeafloorIsExactAtEveryCell) {
  const fs::path out = MakeWorkspace("Dem.Sloped", GridCloud(100, 50, Plane));
  const DemSummary s = RunDem(Options(), Workspace(out));
  EXPECT_EQ(s.width, 100);
  EXPECT_EQ(s.height, 50);
  EXPECT_EQ(s.cells, 5000);
  const GeoRaster dem = Dem(out);
  EXPECT_EQ(dem.epsg, kEpsg);
  EXPECT_NEAR(dem.x0, kX0, 1e-6);
  EXPECT_NEAR(dem.y0, kY0 + 50 * kCell, 1e-6);
  double max_error = 0;
  for (int r = 0; r < dem.Height(); ++r) {
    for (int c = 0; c < dem.Width(); ++c) {
      max_error = std::max(max_error, std::abs(dem.bands[0].at<float>(r, c) - Plane(dem.CellX(c), dem.CellY(r))));
      EXPECT_EQ(dem.bands[2].at<float>(r, c), 4.f);  // count
      EXPECT_EQ(dem.bands[3].at<float>(r, c), 0.f);  // source: stereo
    }
  }
  EXPECT_LT(max_error, 2e-5);  // float32 heights of -30 m
  // One pair's four points share their error: the sigma is theirs, not halved.
  EXPECT_NEAR(dem.bands[1].at<float>(10, 10), 0.01, 1e-6);
}

TEST(Dem, GeoTiffCarriesCrsNoDataAndBandNames) {
  // A hole in the middle: no data there.
  DenseCloud c = GridCloud(40, 40, [](double, double) { return -25.0; });
  const DenseCloud holed = Without(c, [](double x, double y) { return x > 0.3 && x < 0.5 && y > 0.3 && y < 0.5; });
  const fs::path out = MakeWorkspace("Dem.GeoTiff", holed);
  RunDem(Options(), Workspace(out));
  const GeoRaster dem = Dem(out);
  ASSERT_EQ(dem.bands.size(), 4u);
  EXPECT_EQ(dem.band_names[0], "elevation_m");
  EXPECT_EQ(dem.band_names[1], "sigma_m");
  EXPECT_EQ(dem.band_names[2], "count");
  EXPECT_EQ(dem.band_names[3].rfind("source (0 stereo", 0), 0u) << dem.band_names[3];
  EXPECT_TRUE(std::isnan(dem.bands[0].at<float>(40 - 20, 20)));
  EXPECT_FALSE(std::isnan(dem.bands[0].at<float>(2, 2)));
  std::string output;
  const std::string dem_path = Workspace(out).Products().Dem().string();
  ASSERT_EQ(testing::RunCommand("gdalinfo " + dem_path, &output), 0);
  for (const char* needle : {"EPSG\",32755", "NoData Value=nan", "Description = elevation_m", "LAYOUT=COG"}) {
    EXPECT_NE(output.find(needle), std::string::npos) << needle << "\n" << output;
  }
  for (const fs::path& p : {Workspace(out).Products().DemHillshade(), Workspace(out).Products().Traversability()}) {
    EXPECT_EQ(RasterEpsg(p.string()), kEpsg) << p;
  }
}

TEST(Dem, TiledAndUntiledGiveTheSameDem) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.004);
  DenseCloud c = GridCloud(150, 90, [&](double x, double y) { return Plane(x, y) + 0.03 * std::sin(9 * x) + noise(rng); });
  // Two holes and a spike, so that the filters work across tile borders.
  for (size_t i = 0; i < c.size(); i += 997) c.xyz[i].z() += 0.5f;
  const fs::path out = MakeWorkspace("Dem.Tiles", c);
  DemOptions o = Options();
  o.median_filter_cells = 3;
  o.fill_holes_cells = 4;
  o.tile_cells = 4096;
  RunDem(o, Workspace(out));
  const GeoRaster one = Dem(out);
  o.tile_cells = 64;
  const DemSummary s = RunDem(o, Workspace(out));
  EXPECT_GT(s.tiles, 4);
  // Run alone, the stage leaves none of its steps' files behind.
  for (const fs::path& p : {Workspace(out).Dem().BinsDir(), Workspace(out).Dem().TilesDir(), Workspace(out).Dem().Plan()}) {
    EXPECT_FALSE(fs::exists(p)) << p;
  }
  const GeoRaster tiled = Dem(out);
  ASSERT_EQ(one.Width(), tiled.Width());
  ASSERT_EQ(one.Height(), tiled.Height());
  for (size_t b = 0; b < one.bands.size(); ++b) {
    cv::Mat a = one.bands[b].clone(), t = tiled.bands[b].clone();
    a.setTo(-999, a != a);
    t.setTo(-999, t != t);
    EXPECT_EQ(cv::countNonZero(a != t), 0) << "band " << b;
  }
}

TEST(Dem, TiledAndUntiledAgreeWithARasterSourceAndInTraversability) {
  // Stereo over part of the area; a sloped, rippled GeoTIFF (cells of 3.3
  // grid cells, its corner off the grid's lattice) beyond it, resampled by
  // GDAL onto each tile with its halo.
  const DenseCloud stereo = GridCloud(150, 60, [](double x, double y) { return Plane(x, y) + 0.02 * std::sin(7 * x); });
  const fs::path out = MakeWorkspace("Dem.TilesRaster", stereo);
  GeoRaster laser;
  laser.x0 = kX0 + 0.013;
  laser.y0 = kY0 + 90 * kCell - 0.007;
  laser.cell_size_m = 3.3 * kCell;
  laser.epsg = kEpsg;
  laser.bands = {cv::Mat(27, 46, CV_32F)};
  for (int r = 0; r < 27; ++r)
    for (int c = 0; c < 46; ++c) laser.bands[0].at<float>(r, c) = static_cast<float>(-30 + 0.01 * c + 0.03 * std::sin(r));
  laser.band_names = {"elevation_m"};
  const fs::path tif = out / "laser.tif";
  WriteGeoTiff(laser, tif.string());
  DemOptions o = Options();
  o.sources = "stereo, " + tif.string() + "@0.05";
  o.median_filter_cells = 3;
  o.fill_holes_cells = 3;
  o.max_slope_deg = 5;
  std::vector<std::vector<cv::Mat>> runs;
  for (const int tile : {4096, 64}) {
    o.tile_cells = tile;
    RunDem(o, Workspace(out));
    std::vector<cv::Mat> bands = Dem(out).bands;
    bands.push_back(ReadGeoTiff(Workspace(out).Products().Traversability().string()).bands[0]);
    runs.push_back(bands);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t b = 0; b < runs[0].size(); ++b) {
    cv::Mat a = runs[0][b].clone(), t = runs[1][b].clone();
    ASSERT_EQ(a.size(), t.size()) << "band " << b;
    EXPECT_GT(cv::countNonZero(a == a), 3000) << "band " << b;
    a.setTo(-999, a != a);
    t.setTo(-999, t != t);
    EXPECT_EQ(cv::countNonZero(a != t), 0) << "band " << b;
  }
  // The raster fills where stereo has nothing (source 1), and both classes
  // occur (the slope makes obstacles of the ripples' flanks).
  EXPECT_GT(cv::countNonZero(runs[0][3] == 1.f), 1000);
  EXPECT_GT(cv::countNonZero(runs[0][3] == 0.f), 1000);
  EXPECT_GT(cv::countNonZero(runs[0][4] == 1.f), 100);
  EXPECT_GT(cv::countNonZero(runs[0][4] == 2.f), 100);
}

TEST(Dem, PointsSpilledToDiskGiveTheSameDemAsPointsInMemory) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.004);
  const DenseCloud c = GridCloud(150, 90, [&](double x, double y) { return Plane(x, y) + noise(rng); });
  const fs::path dir = testing::FreshDir("Dem.Spill");
  std::vector<GeoRaster> dems;
  for (const size_t buffer : {size_t{1} << 25, size_t{1000}}) {
    dem::GridSpec spec;
    spec.cell_size_m = kCell;
    spec.epsg = kEpsg;
    spec.options.tile_cells = 64;
    spec.buffer_points = buffer;
    spec.sources = {dem::Source{true, false, "", 0}};
    const fs::path out = dir / std::to_string(buffer);
    // The steps as the workflow's jobs run them, the cloud in two bins (two
    // dense chunks): 54 000 points through a buffer of 1 000 are appended
    // to their tiles' files 54 times.
    std::vector<fs::path> bins;
    for (int half = 0; half < 2; ++half) {
      bins.push_back(out / "bins" / std::to_string(half));
      dem::Binner binner(spec, 0, bins.back());
      binner.AddCloud(Without(c, [&](double x, double) { return (x < 1.0) == (half == 1); }));
      binner.Finish();
    }
    const dem::GridPlan plan = dem::PlanGrid(spec, bins, {std::nullopt});
    EXPECT_GE(plan.tiles.size(), 6u);
    dem::WritePlan(plan, out / "plan.json");
    const dem::GridPlan read = dem::ReadPlan(out / "plan.json", spec, out / "bins");
    ASSERT_EQ(read.tiles.size(), plan.tiles.size());
    auto tif = [&](const dem::TileKey& k) { return out / "tiles" / (k.Id() + ".tif"); };
    auto info = [&](const dem::TileKey& k) { return out / "tiles" / (k.Id() + ".json"); };
    fs::create_directories(out / "tiles");
    for (const dem::TileKey& key : read.tiles) dem::EstimateTile(spec, read, key, tif(key), info(key));
    const dem::GridResult r = dem::MergeTiles(spec, read, tif, info, out,
                                              {out / "dem.tif", out / "hillshade.tif", out / "preview.png",
                                               out / "traversability.tif"});
    EXPECT_EQ(r.points, static_cast<long>(c.size()));
    EXPECT_EQ(r.cells, 150 * 90);
    dems.push_back(ReadGeoTiff((out / "dem.tif").string()));

    // Bad step files are named. A plan made with another tile size:
    dem::GridSpec other = spec;
    other.options.tile_cells = 128;
    testing::ExpectErrorAt([&] { dem::ReadPlan(out / "plan.json", other, out / "bins"); }, "plan.json", "tile_cells");
    // A tile file cut short:
    const fs::path bin_file = bins[0] / (read.tiles[0].Id() + ".bin");
    ASSERT_TRUE(fs::exists(bin_file));
    fs::resize_file(bin_file, fs::file_size(bin_file) - 3);
    testing::ExpectErrorAt([&] { dem::EstimateTile(spec, read, read.tiles[0], tif(read.tiles[0]), info(read.tiles[0])); },
                           bin_file.filename().string(), "not whole 20-byte records");
    // A tile whose job did not finish:
    fs::remove(tif(read.tiles[1]));
    testing::ExpectErrorAt(
        [&] { dem::MergeTiles(spec, read, tif, info, out, {out / "d.tif", out / "h.tif", out / "p.png", out / "t.tif"}); },
        tif(read.tiles[1]).filename().string(), "did not finish");
  }
  ASSERT_EQ(dems[0].Width(), dems[1].Width());
  for (size_t b = 0; b < dems[0].bands.size(); ++b) {
    cv::Mat a = dems[0].bands[b].clone(), t = dems[1].bands[b].clone();
    EXPECT_GT(cv::countNonZero(a == a), 10000) << "band " << b;
    a.setTo(-999, a != a);
    t.setTo(-999, t != t);
    EXPECT_EQ(cv::countNonZero(a != t), 0) << "band " << b;
  }
}

TEST(Dem, MedianFilterRemovesSpikesAndHoleFillingClosesSmallHolesOnly) {
  // A flat floor; one cell lifted by 1 m; a 2-cell and a 12-cell wide gap across the grid.
  DenseCloud c = GridCloud(60, 20, [](double x, double) {
    const double u = (x - kX0) / kCell;
    return (u > 10.5 && u < 11.0) ? -20.0 + 1.0 : -20.0;
  });
  const DenseCloud gapped = Without(c, [](double x, double) {
    const int col = static_cast<int>(std::floor(x / kCell));
    return (col >= 20 && col < 22) || (col >= 35 && col < 47);
  });
  const fs::path out = MakeWorkspace("Dem.Filters", gapped);
  RunDem(Options(), Workspace(out));
  const GeoRaster raw = Dem(out);
  // The spike: its row of cells (column 10, the points at u 10.75 lifted).
  EXPECT_NEAR(raw.bands[0].at<float>(5, 10), -19.5, 1e-3);
  EXPECT_TRUE(std::isnan(raw.bands[0].at<float>(5, 20)));
  DemOptions o = Options();
  o.median_filter_cells = 3;
  o.fill_holes_cells = 4;
  const DemSummary s = RunDem(o, Workspace(out));
  const GeoRaster filtered = Dem(out);
  EXPECT_NEAR(filtered.bands[0].at<float>(5, 10), -20.0, 1e-4);
  EXPECT_NEAR(filtered.bands[0].at<float>(5, 20), -20.0, 1e-4);  // a 2-cell gap: filled
  EXPECT_EQ(filtered.bands[2].at<float>(5, 20), 0.f);             // count 0 marks a filled cell
  EXPECT_TRUE(std::isnan(filtered.bands[0].at<float>(5, 40)));     // a 12-cell gap: left
  EXPECT_EQ(s.cells, static_cast<long>(60 * 20 - 12 * 20));
}

TEST(Dem, EstimatorsAndSigmaOfPairs) {
  // Three pairs in a cell: 10, 11 and 30 (an outlier); sigma 1 each.
  std::vector<dem::CellPoint> p = {{10, 1, 0, 0}, {11, 1, 0, 1}, {30, 1, 0, 2}};
  std::vector<dem::CellPoint> q = p;
  EXPECT_NEAR(dem::EstimateCell(q, dem::Estimator::kMedian).z, 11, 1e-6);
  q = p;
  EXPECT_NEAR(dem::EstimateCell(q, dem::Estimator::kMean).z, 17, 1e-5);
  q = p;
  EXPECT_NEAR(dem::EstimateCell(q, dem::Estimator::kMin).z, 10, 1e-6);
  q = p;
  EXPECT_NEAR(dem::EstimateCell(q, dem::Estimator::kMax).z, 30, 1e-6);
  // Independent pairs that agree: sigma / sqrt(n); one pair's many points: its sigma.
  std::vector<dem::CellPoint> agree = {{5, 0.2f, 0, 0}, {5, 0.2f, 0, 1}, {5, 0.2f, 0, 2}, {5, 0.2f, 0, 3}};
  EXPECT_NEAR(dem::EstimateCell(agree, dem::Estimator::kWeighted).sigma, 0.1, 1e-6);
  std::vector<dem::CellPoint> one_pair = {{5, 0.2f, 0, 7}, {5, 0.2f, 0, 7}, {5, 0.2f, 0, 7}, {5, 0.2f, 0, 7}};
  EXPECT_NEAR(dem::EstimateCell(one_pair, dem::Estimator::kWeighted).sigma, 0.2, 1e-6);
  // Scatter beyond the sigmas inflates; the pose part is not averaged away.
  std::vector<dem::CellPoint> scatter = {{0, 0.01f, 0, 0}, {1, 0.01f, 0, 1}};
  EXPECT_GT(dem::EstimateCell(scatter, dem::Estimator::kWeighted).sigma, 0.4);
  std::vector<dem::CellPoint> pose = {{5, 0.05f, 0.05f, 0}, {5, 0.05f, 0.05f, 1}};
  EXPECT_NEAR(dem::EstimateCell(pose, dem::Estimator::kWeighted).sigma, 0.05, 1e-6);
}

TEST(Dem, FusionPoliciesOnConstructedSources) {
  // Stereo over the left half at -30 (sigma 1 cm); an XYZ survey over all of it at -30.2 (sigma 2 cm).
  const DenseCloud stereo = GridCloud(25, 20, [](double, double) { return -30.0; });
  const fs::path out = MakeWorkspace("Dem.Fusion", stereo);
  std::string xyz = "# x y z\n";
  for (int r = 0; r < 20; ++r) {
    for (int c = 0; c < 50; ++c) {
      xyz += fmt::format("{:.4f},{:.4f},-30.2\n", kX0 + (c + 0.5) * kCell, kY0 + (r + 0.5) * kCell);
    }
  }
  const fs::path file = testing::WriteText(out, "multibeam.xyz", xyz);
  DemOptions o = Options();
  o.min_points = 1;
  o.sources = "stereo, " + file.string() + "@0.02";
  RunDem(o, Workspace(out));
  GeoRaster dem = Dem(out);
  ASSERT_EQ(dem.Width(), 50);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 5), -30.0, 1e-5);   // stereo first
  EXPECT_EQ(dem.bands[3].at<float>(10, 5), 0.f);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 40), -30.2, 1e-5);  // multibeam where stereo has nothing
  EXPECT_EQ(dem.bands[3].at<float>(10, 40), 1.f);
  // The other priority order.
  o.sources = file.string() + "@0.02, stereo";
  RunDem(o, Workspace(out));
  dem = Dem(out);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 5), -30.2, 1e-5);
  // Weighted: inverse-variance mean where both are valid: (4 * -30 + 1 * -30.2) / 5.
  o.fusion = "weighted";
  RunDem(o, Workspace(out));
  dem = Dem(out);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 5), -30.04, 1e-4);
  EXPECT_NEAR(dem.bands[1].at<float>(10, 5), 1 / std::sqrt(1 / 1e-4 + 1 / 4e-4), 1e-5);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 40), -30.2, 1e-5);
  // A GeoTIFF DEM source (resampled onto the grid) as the fallback.
  GeoRaster laser;
  laser.x0 = kX0;
  laser.y0 = kY0 + 20 * kCell;
  laser.cell_size_m = 2 * kCell;
  laser.epsg = kEpsg;
  laser.bands = {cv::Mat(10, 25, CV_32F, cv::Scalar(-30.5))};
  laser.band_names = {"elevation_m"};
  const fs::path tif = out / "laser.tif";
  WriteGeoTiff(laser, tif.string());
  o.fusion = "priority";
  o.sources = "stereo, " + tif.string() + "@0.05";
  RunDem(o, Workspace(out));
  dem = Dem(out);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 5), -30.0, 1e-5);
  EXPECT_NEAR(dem.bands[0].at<float>(10, 40), -30.5, 1e-4);
  EXPECT_NEAR(dem.bands[1].at<float>(10, 40), 0.05, 1e-6);
}

TEST(Dem, TraversabilityClassesBySlopeAndRoughness) {
  // Left half level, right half at 40 degrees.
  const double tan40 = std::tan(40 * M_PI / 180);
  const fs::path out = MakeWorkspace("Dem.Traversability", GridCloud(60, 30, [&](double x, double) {
                                       const double u = x - kX0 - 0.6;
                                       return -20.0 + (u > 0 ? tan40 * u : 0.0);
                                     }));
  RunDem(Options(), Workspace(out));
  const GeoRaster classes = ReadGeoTiff(Workspace(out).Products().Traversability().string());
  EXPECT_EQ(classes.bands[0].at<float>(15, 10), 1.f);  // navigable
  EXPECT_EQ(classes.bands[0].at<float>(15, 50), 2.f);  // obstacle
  EXPECT_EQ(classes.bands[0].at<float>(0, 0), 0.f);    // the corner lacks half its window: unknown
}

TEST(Dem, BadInputIsRefusedWithTheReason) {
  const DenseCloud c = GridCloud(4, 4, [](double, double) { return -1.0; });
  const fs::path camera_only = MakeWorkspace("Dem.CameraOnly", c, false);
  testing::ExpectErrorAt([&] { RunDem(Options(), Workspace(camera_only)); }, "mission_info.yaml", "not georeferenced");
  const fs::path missing = MakeWorkspace("Dem.NoDense", c);
  fs::remove(Workspace(missing).Dense().Manifest());
  testing::ExpectErrorAt([&] { RunDem(Options(), Workspace(missing)); }, "manifest.json", "run seamap dense first");
  const fs::path bad_xyz = MakeWorkspace("Dem.BadXyz", c);
  const fs::path file = testing::WriteText(bad_xyz, "bad.xyz", "1 2 3\n4 five 6\n");
  DemOptions o = Options();
  o.sources = "stereo," + file.string() + "@0.1";
  testing::ExpectErrorAt([&] { RunDem(o, Workspace(bad_xyz)); }, testing::At(file, 2), "expected three numbers");
}

TEST(DemOptions, DefaultsPassAndEachConstraintFails) {
  testing::ExpectDefaultsPassAndEachBreakFails<DemOptions>({
      {[](DemOptions* o) { o->cell_size_m = -1; }, "cell_size_m"},
      {[](DemOptions* o) { o->cell_gsd = 0; }, "cell_gsd"},
      {[](DemOptions* o) { o->estimator = "mode"; }, "estimator"},
      {[](DemOptions* o) { o->min_points = 0; }, "min_points"},
      {[](DemOptions* o) { o->sources = ""; }, "sources"},
      {[](DemOptions* o) { o->sources = "stereo, stereo"; }, "twice"},
      {[](DemOptions* o) { o->sources = "laser.tif"; }, "PATH@SIGMA_M"},
      {[](DemOptions* o) { o->sources = "laser.tif@-1"; }, "positive"},
      {[](DemOptions* o) { o->sources = "laser.las@0.1"; }, ".tif"},
      {[](DemOptions* o) { o->fusion = "max"; }, "fusion"},
      {[](DemOptions* o) { o->median_filter_cells = 4; }, "median_filter_cells"},
      {[](DemOptions* o) { o->fill_holes_cells = -1; }, "fill_holes_cells"},
      {[](DemOptions* o) { o->tile_cells = 10; }, "tile_cells"},
      {[](DemOptions* o) { o->buffer_mb = 8; }, "buffer_mb"},
      {[](DemOptions* o) { o->max_slope_deg = 90; }, "max_slope_deg"},
      {[](DemOptions* o) { o->max_roughness_m = 0; }, "max_roughness_m"},
      {[](DemOptions* o) { o->window_cells = 4; }, "window_cells"},
      {[](DemOptions* o) { o->preview_px = 10; }, "preview_px"}});
}

}  // namespace
}  // namespace seamap
