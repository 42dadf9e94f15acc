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
// descriptions), atomically; epsg 0 writes an image raster (no CRS, no
// georeferencing). Throws IoError.
void WriteGeoTiff(const GeoRaster& raster, const std::string& path);
// Reads every band as CV_32F; throws IoError/InputError (e.g. no CRS).
GeoRaster ReadGeoTiff(const std::string& path);
// The same for a window (NaN where it leaves the raster); x0, y0 are the
// window's corner. `size` (optional) receives the whole raster's size.
GeoRaster ReadGeoTiffWindow(const std::string& path, const cv::Rect& window, cv::Size* size = nullptr);
// The raster's georeferencing and band names, no bands; `size` its size.
GeoRaster ReadGeoTiffHeader(const std::string& path, cv::Size* size);

// Band `band` (1-based) of the raster file `path`, in any CRS GDAL knows,
// resampled (bilinear) onto the window (width x height cells) of `grid`
// (its x0, y0, cell size and EPSG); NaN where the source has no data.
// Throws IoError (unreadable), InputError (no CRS).
cv::Mat WarpToGrid(const std::string& path, int band, const GeoRaster& grid, int width, int height);
// The hillshade (GDAL's gdaldem: 8-bit, sun from 315 deg at 45 deg, edges
// computed, 0 = no data) of band 1 of `dem_path`, as a COG (atomically).
void WriteHillshadeCog(const std::string& dem_path, const std::string& path);

// Band `band` (1-based) of a raster file resampled (GDAL's average) to at
// most `max_size` pixels along its longer side, CV_32F, NaN = no data.
cv::Mat ReadRasterOverview(const std::string& path, int band, int max_size);
// The EPSG code of a raster file's CRS (0 when it has none or no code).
int RasterEpsg(const std::string& path);
// The CRS of an EPSG code as WKT2 (for sidecars) and as ESRI WKT (a .prj
// file's content). Throws Error for an unknown code.
std::string CrsWkt(int epsg);
std::string EsriWkt(int epsg);
// The bounding box (x_min, y_min, x_max, y_max) of a raster file in EPSG `epsg`.
cv::Vec4d RasterExtent(const std::string& path, int epsg);

// A large float raster on disk (tiled GeoTIFF, no compression), filled and
// read by windows so that memory stays bounded by a window, then copied to a
// Cloud Optimized GeoTIFF. The file is removed by the destructor.
class GeoTiffScratch {
 public:
  // `grid` gives the georeferencing and band names (its bands are ignored);
  // `byte`: unsigned 8-bit bands without a no-data value (else float, NaN).
  GeoTiffScratch(const std::string& path, const GeoRaster& grid, int width, int height, bool byte = false);
  ~GeoTiffScratch();
  GeoTiffScratch(const GeoTiffScratch&) = delete;
  GeoTiffScratch& operator=(const GeoTiffScratch&) = delete;

  int Width() const { return width_; }
  int Height() const { return height_; }
  // Writes `bands` (CV_32F, one per band) at (col0, row0); the window must lie inside.
  void Write(int col0, int row0, const std::vector<cv::Mat>& bands);
  // Reads the window (col0, row0, w, h), NaN where it leaves the raster.
  std::vector<cv::Mat> Read(int col0, int row0, int w, int h) const;
  // Copies the raster to a COG at `path` (atomically; DEFLATE, NaN no-data).
  void SaveCog(const std::string& path) const;
  // The file (for GDAL tools; call Flush first).
  const std::string& path() const { return path_; }
  void Flush();

 private:
  std::string path_;
  GeoRaster grid_;
  int width_, height_;
  void* dataset_;  // GDALDataset*
};

}  // namespace seamap
