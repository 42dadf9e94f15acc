// Georeferenced float rasters and their GeoTIFF (Cloud Optimized) I/O on GDAL.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace seamap {

// North-up grid: pixel (col, row) covers x in [x0 + col*cell, x0 + (col+1)*cell),
// y in (y0 - (row+1)*cell, y0 - row*cell]; (x0, y0) is the top-left corner.
struct GeoRaster {
  double x0 = 0.0, y0 = 0.0;  // metres in the CRS
  double cell_size_m = 0.0;
  int epsg = 0;
  std::vector<cv::Mat> bands;  // CV_32F, all the same size; NaN = no data
  std::vector<std::string> band_names;

  int Width() const { return bands.empty() ? 0 : bands[0].cols; }
  int Height() const { return bands.empty() ? 0 : bands[0].rows; }
  // Centre of a cell in CRS coordinates.
  double CellX(int col) const { return x0 + (col + 0.5) * cell_size_m; }
  double CellY(int row) const { return y0 - (row + 0.5) * cell_size_m; }
  // Bilinear value of band `b` at CRS point (x, y); NaN outside or next to no-data.
  double Sample(int b, double x, double y) const;
};

// Writes a Cloud Optimized GeoTIFF (DEFLATE, EPSG embedded, NaN no-data, band
// descriptions), atomically. Throws IoError.
void WriteGeoTiff(const GeoRaster& raster, const std::string& path);
// Reads every band as CV_32F; throws IoError/InputError (e.g. no CRS).
GeoRaster ReadGeoTiff(const std::string& path);

}  // namespace seamap
