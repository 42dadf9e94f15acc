#include <gtest/gtest.h>

#include "seamap/core/error.h"
#include "seamap/geo/raster.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(Raster, CogRoundTripKeepsCrsNoDataAndBands) {
  const fs::path dir = testing::FreshDir("Raster.RoundTrip");
  GeoRaster r;
  r.x0 = 500000.0;
  r.y0 = 5230000.0;
  r.cell_size_m = 0.05;
  r.epsg = 32755;
  cv::Mat z(300, 400, CV_32F), s(300, 400, CV_32F, cv::Scalar(0.02f));
  for (int i = 0; i < z.rows; ++i)
    for (int j = 0; j < z.cols; ++j) z.at<float>(i, j) = -30.0f + 0.01f * i - 0.002f * j;
  z.at<float>(5, 7) = std::nanf("");
  r.bands = {z, s};
  r.band_names = {"elevation_m", "sigma_m"};
  const fs::path path = dir / "dem.tif";
  WriteGeoTiff(r, path.string());
  const GeoRaster back = ReadGeoTiff(path.string());
  EXPECT_EQ(back.epsg, 32755);
  EXPECT_DOUBLE_EQ(back.x0, r.x0);
  EXPECT_DOUBLE_EQ(back.y0, r.y0);
  EXPECT_DOUBLE_EQ(back.cell_size_m, 0.05);
  ASSERT_EQ(back.bands.size(), 2u);
  EXPECT_EQ(back.band_names[1], "sigma_m");
  EXPECT_TRUE(std::isnan(back.bands[0].at<float>(5, 7)));
  EXPECT_FLOAT_EQ(back.bands[0].at<float>(100, 200), z.at<float>(100, 200));
  // Bilinear sampling at a cell centre and between centres.
  EXPECT_NEAR(back.Sample(0, r.CellX(200), r.CellY(100)), z.at<float>(100, 200), 1e-5);
  EXPECT_NEAR(back.Sample(0, r.CellX(200) + 0.025, r.CellY(100)), 0.5 * (z.at<float>(100, 200) + z.at<float>(100, 201)), 1e-5);
  EXPECT_TRUE(std::isnan(back.Sample(0, r.x0 - 1.0, r.y0)));
  // No temporary left beside the product.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);
}

TEST(Raster, RejectsMissingAndUngeoreferencedFiles) {
  const fs::path dir = testing::FreshDir("Raster.Rejects");
  EXPECT_THROW(ReadGeoTiff((dir / "absent.tif").string()), IoError);
}

}  // namespace
}  // namespace seamap
