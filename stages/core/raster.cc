#include "seamap/geo/raster.h"

#include <cmath>
#include <mutex>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {
namespace {
void RegisterGdal() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}
}  // namespace

double GeoRaster::Sample(int b, double x, double y) const {
  const double fc = (x - x0) / cell_size_m - 0.5, fr = (y0 - y) / cell_size_m - 0.5;
  const int c = static_cast<int>(std::floor(fc)), r = static_cast<int>(std::floor(fr));
  if (c < 0 || r < 0 || c + 1 >= Width() || r + 1 >= Height()) return std::nan("");
  const double tc = fc - c, tr = fr - r;
  const cv::Mat& m = bands[b];
  const double v00 = m.at<float>(r, c), v01 = m.at<float>(r, c + 1), v10 = m.at<float>(r + 1, c),
               v11 = m.at<float>(r + 1, c + 1);
  return (1 - tr) * ((1 - tc) * v00 + tc * v01) + tr * ((1 - tc) * v10 + tc * v11);
}

void WriteGeoTiff(const GeoRaster& raster, const std::string& path) {
  RegisterGdal();
  SEAMAP_CHECK(!raster.bands.empty());
  const int w = raster.Width(), h = raster.Height(), n = static_cast<int>(raster.bands.size());
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* cog = GetGDALDriverManager()->GetDriverByName("COG");
  if (!mem || !cog) throw IoError(path, "GDAL lacks the MEM or COG driver");
  GDALDataset* ds = mem->Create("", w, h, n, GDT_Float32, nullptr);
  if (!ds) throw IoError(path, std::string("GDAL cannot allocate the raster: ") + CPLGetLastErrorMsg());
  double gt[6] = {raster.x0, raster.cell_size_m, 0.0, raster.y0, 0.0, -raster.cell_size_m};
  ds->SetGeoTransform(gt);
  OGRSpatialReference srs;
  if (srs.importFromEPSG(raster.epsg) != OGRERR_NONE) {
    GDALClose(ds);
    throw IoError(path, "unknown EPSG code " + std::to_string(raster.epsg));
  }
  ds->SetSpatialRef(&srs);
  for (int b = 0; b < n; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b + 1);
    cv::Mat m = raster.bands[b].isContinuous() ? raster.bands[b] : raster.bands[b].clone();
    SEAMAP_CHECK(m.type() == CV_32F && m.cols == w && m.rows == h);
    if (band->RasterIO(GF_Write, 0, 0, w, h, m.ptr<float>(), w, h, GDT_Float32, 0, 0) != CE_None) {
      GDALClose(ds);
      throw IoError(path, "GDAL failed to fill band " + std::to_string(b + 1));
    }
    band->SetNoDataValue(std::nan(""));
    if (b < static_cast<int>(raster.band_names.size())) band->SetDescription(raster.band_names[b].c_str());
  }
  AtomicFile out(path);
  const char* options[] = {"COMPRESS=DEFLATE", "PREDICTOR=YES", "BLOCKSIZE=256", nullptr};
  GDALDataset* file = cog->CreateCopy(out.temp_path().c_str(), ds, FALSE, const_cast<char**>(options), nullptr, nullptr);
  GDALClose(ds);
  if (!file) throw IoError(path, std::string("GDAL COG write failed: ") + CPLGetLastErrorMsg());
  GDALClose(file);
  out.Commit();
}

GeoRaster ReadGeoTiff(const std::string& path) {
  RegisterGdal();
  if (!fs::exists(path)) throw IoError(path, "does not exist");
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!ds) throw IoError(path, "GDAL cannot open it as a raster");
  GeoRaster r;
  double gt[6];
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  if (ds->GetGeoTransform(gt) != CE_None || !srs) {
    GDALClose(ds);
    throw InputError(path, 0, "raster has no georeferencing (geotransform and CRS expected)");
  }
  if (gt[2] != 0.0 || gt[4] != 0.0 || std::abs(gt[1] + gt[5]) > 1e-12 * std::abs(gt[1])) {
    GDALClose(ds);
    throw InputError(path, 0, "expected a north-up raster with square cells");
  }
  r.x0 = gt[0];
  r.y0 = gt[3];
  r.cell_size_m = gt[1];
  const char* code = srs->GetAuthorityCode(nullptr);
  r.epsg = code ? std::atoi(code) : 0;
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  for (int b = 1; b <= ds->GetRasterCount(); ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    cv::Mat m(h, w, CV_32F);
    if (band->RasterIO(GF_Read, 0, 0, w, h, m.ptr<float>(), w, h, GDT_Float32, 0, 0) != CE_None) {
      GDALClose(ds);
      throw IoError(path, "read error in band " + std::to_string(b));
    }
    int has_nodata = 0;
    const double nodata = band->GetNoDataValue(&has_nodata);
    if (has_nodata && !std::isnan(nodata)) m.setTo(std::nan(""), m == static_cast<float>(nodata));
    r.bands.push_back(m);
    r.band_names.push_back(band->GetDescription());
  }
  GDALClose(ds);
  return r;
}

}  // namespace seamap
