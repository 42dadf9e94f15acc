#include "seamap/geo/raster.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <gdalwarper.h>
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
  if (raster.epsg != 0) {
    double gt[6] = {raster.x0, raster.cell_size_m, 0.0, raster.y0, 0.0, -raster.cell_size_m};
    ds->SetGeoTransform(gt);
    OGRSpatialReference srs;
    if (srs.importFromEPSG(raster.epsg) != OGRERR_NONE) {
      GDALClose(ds);
      throw IoError(path, "unknown EPSG code " + std::to_string(raster.epsg));
    }
    ds->SetSpatialRef(&srs);
  }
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

namespace {
// A GDAL dataset with the grid's georeferencing and band descriptions.
void Georeference(GDALDataset* ds, const GeoRaster& grid, const std::string& path, bool nan_nodata = true) {
  double gt[6] = {grid.x0, grid.cell_size_m, 0.0, grid.y0, 0.0, -grid.cell_size_m};
  ds->SetGeoTransform(gt);
  OGRSpatialReference srs;
  if (srs.importFromEPSG(grid.epsg) != OGRERR_NONE) throw IoError(path, "unknown EPSG code " + std::to_string(grid.epsg));
  ds->SetSpatialRef(&srs);
  for (int b = 0; b < ds->GetRasterCount(); ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b + 1);
    if (nan_nodata) band->SetNoDataValue(std::nan(""));
    if (b < static_cast<int>(grid.band_names.size())) {
      const std::string& name = grid.band_names[b];
      band->SetDescription(name.c_str());
      // Colour bands are marked as such (QGIS shows them as an RGB image).
      if (name == "red") band->SetColorInterpretation(GCI_RedBand);
      if (name == "green") band->SetColorInterpretation(GCI_GreenBand);
      if (name == "blue") band->SetColorInterpretation(GCI_BlueBand);
      if (name == "alpha") band->SetColorInterpretation(GCI_AlphaBand);
    }
  }
}
}  // namespace

GeoTiffScratch::GeoTiffScratch(const std::string& path, const GeoRaster& grid, int width, int height, bool byte)
    : path_(path), grid_(grid), width_(width), height_(height) {
  RegisterGdal();
  SEAMAP_CHECK(width > 0 && height > 0 && !grid.band_names.empty());
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!gtiff) throw IoError(path, "GDAL lacks the GTiff driver");
  const char* options[] = {"TILED=YES", "BLOCKXSIZE=256", "BLOCKYSIZE=256", "BIGTIFF=IF_SAFER", "SPARSE_OK=TRUE", nullptr};
  // Unwritten blocks (SPARSE_OK) read as the no-data value, NaN.
  GDALDataset* ds = gtiff->Create(path.c_str(), width, height, static_cast<int>(grid.band_names.size()),
                                  byte ? GDT_Byte : GDT_Float32, const_cast<char**>(options));
  if (!ds) throw IoError(path, std::string("GDAL cannot create the raster: ") + CPLGetLastErrorMsg());
  Georeference(ds, grid, path, !byte);
  dataset_ = ds;
}

GeoTiffScratch::~GeoTiffScratch() {
  GDALClose(static_cast<GDALDataset*>(dataset_));
  std::error_code ec;
  fs::remove(path_, ec);
}

void GeoTiffScratch::Write(int col0, int row0, const std::vector<cv::Mat>& bands) {
  auto* ds = static_cast<GDALDataset*>(dataset_);
  SEAMAP_CHECK(static_cast<int>(bands.size()) == ds->GetRasterCount());
  for (size_t b = 0; b < bands.size(); ++b) {
    cv::Mat m = bands[b].isContinuous() ? bands[b] : bands[b].clone();
    SEAMAP_CHECK(m.type() == CV_32F && col0 >= 0 && row0 >= 0 && col0 + m.cols <= width_ && row0 + m.rows <= height_);
    if (ds->GetRasterBand(static_cast<int>(b) + 1)
            ->RasterIO(GF_Write, col0, row0, m.cols, m.rows, m.ptr<float>(), m.cols, m.rows, GDT_Float32, 0, 0) !=
        CE_None) {
      throw IoError(path_, std::string("GDAL write failed: ") + CPLGetLastErrorMsg());
    }
  }
}

std::vector<cv::Mat> GeoTiffScratch::Read(int col0, int row0, int w, int h) const {
  auto* ds = static_cast<GDALDataset*>(dataset_);
  std::vector<cv::Mat> out;
  const int c0 = std::max(0, col0), r0 = std::max(0, row0), c1 = std::min(width_, col0 + w),
            r1 = std::min(height_, row0 + h);
  for (int b = 1; b <= ds->GetRasterCount(); ++b) {
    cv::Mat m(h, w, CV_32F, cv::Scalar(std::nan("")));
    if (c1 > c0 && r1 > r0) {
      cv::Mat part(r1 - r0, c1 - c0, CV_32F);
      if (ds->GetRasterBand(b)->RasterIO(GF_Read, c0, r0, part.cols, part.rows, part.ptr<float>(), part.cols,
                                         part.rows, GDT_Float32, 0, 0) != CE_None) {
        throw IoError(path_, std::string("GDAL read failed: ") + CPLGetLastErrorMsg());
      }
      part.copyTo(m(cv::Rect(c0 - col0, r0 - row0, part.cols, part.rows)));
    }
    out.push_back(m);
  }
  return out;
}

void GeoTiffScratch::Flush() { static_cast<GDALDataset*>(dataset_)->FlushCache(); }

void GeoTiffScratch::SaveCog(const std::string& path) const {
  auto* ds = static_cast<GDALDataset*>(dataset_);
  ds->FlushCache();
  GDALDriver* cog = GetGDALDriverManager()->GetDriverByName("COG");
  if (!cog) throw IoError(path, "GDAL lacks the COG driver");
  AtomicFile out(path);
  const char* options[] = {"COMPRESS=DEFLATE", "PREDICTOR=YES", "BLOCKSIZE=256", "BIGTIFF=IF_SAFER", nullptr};
  GDALDataset* file = cog->CreateCopy(out.temp_path().c_str(), ds, FALSE, const_cast<char**>(options), nullptr, nullptr);
  if (!file) throw IoError(path, std::string("GDAL COG write failed: ") + CPLGetLastErrorMsg());
  GDALClose(file);
  out.Commit();
}

namespace {
GDALDataset* OpenGeoreferenced(const std::string& path) {
  RegisterGdal();
  if (!fs::exists(path)) throw IoError(path, "does not exist");
  auto* src = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!src) throw IoError(path, "GDAL cannot open it as a raster");
  double gt[6];
  if (src->GetGeoTransform(gt) != CE_None || !src->GetSpatialRef()) {
    GDALClose(src);
    throw InputError(path, 0, "raster has no georeferencing (geotransform and CRS expected)");
  }
  return src;
}
}  // namespace

cv::Mat WarpToGrid(const std::string& path, int band, const GeoRaster& grid, int width, int height) {
  GDALDataset* src = OpenGeoreferenced(path);
  if (band < 1 || band > src->GetRasterCount()) {
    GDALClose(src);
    throw InputError(path, 0, "band " + std::to_string(band) + " expected");
  }
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDataset* dst = mem->Create("", width, height, 1, GDT_Float32, nullptr);
  GeoRaster g = grid;
  g.band_names = {"value"};
  Georeference(dst, g, path);
  dst->GetRasterBand(1)->Fill(std::nan(""));
  GDALWarpOptions* warp = GDALCreateWarpOptions();
  warp->hSrcDS = src;
  warp->hDstDS = dst;
  warp->nBandCount = 1;
  warp->panSrcBands = static_cast<int*>(CPLMalloc(sizeof(int)));
  warp->panSrcBands[0] = band;
  warp->panDstBands = static_cast<int*>(CPLMalloc(sizeof(int)));
  warp->panDstBands[0] = 1;
  warp->eResampleAlg = GRA_Bilinear;
  int has_nodata = 0;
  const double nodata = src->GetRasterBand(band)->GetNoDataValue(&has_nodata);
  if (has_nodata) {
    warp->padfSrcNoDataReal = static_cast<double*>(CPLMalloc(sizeof(double)));
    warp->padfSrcNoDataReal[0] = nodata;
  }
  warp->padfDstNoDataReal = static_cast<double*>(CPLMalloc(sizeof(double)));
  warp->padfDstNoDataReal[0] = std::nan("");
  warp->pTransformerArg = GDALCreateGenImgProjTransformer2(src, dst, nullptr);
  warp->pfnTransformer = GDALGenImgProjTransform;
  CPLErr err = CE_Failure;
  if (warp->pTransformerArg) {
    GDALWarpOperation operation;
    if (operation.Initialize(warp) == CE_None) err = operation.ChunkAndWarpImage(0, 0, width, height);
    GDALDestroyGenImgProjTransformer(warp->pTransformerArg);
  }
  GDALDestroyWarpOptions(warp);
  cv::Mat out(height, width, CV_32F);
  if (err == CE_None) {
    err = dst->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, width, height, out.ptr<float>(), width, height, GDT_Float32,
                                          0, 0);
  }
  GDALClose(dst);
  GDALClose(src);
  if (err != CE_None) throw IoError(path, std::string("GDAL cannot resample it: ") + CPLGetLastErrorMsg());
  return out;
}

void WriteHillshadeCog(const std::string& dem_path, const std::string& path) {
  GDALDataset* src = OpenGeoreferenced(dem_path);
  const fs::path tmp = fs::path(path).parent_path() / ("." + fs::path(path).filename().string() + ".gdaldem.tif");
  const char* args[] = {"-compute_edges", "-of", "GTiff", "-co", "TILED=YES", nullptr};
  GDALDEMProcessingOptions* o = GDALDEMProcessingOptionsNew(const_cast<char**>(args), nullptr);
  int usage_error = 0;
  GDALDatasetH shade = GDALDEMProcessing(tmp.c_str(), src, "hillshade", nullptr, o, &usage_error);
  GDALDEMProcessingOptionsFree(o);
  GDALClose(src);
  if (!shade) throw IoError(path, std::string("GDAL hillshade failed: ") + CPLGetLastErrorMsg());
  GDALDriver* cog = GetGDALDriverManager()->GetDriverByName("COG");
  AtomicFile out(path);
  const char* options[] = {"COMPRESS=DEFLATE", "BLOCKSIZE=256", "BIGTIFF=IF_SAFER", nullptr};
  GDALDataset* file = cog ? cog->CreateCopy(out.temp_path().c_str(), GDALDataset::FromHandle(shade), FALSE,
                                            const_cast<char**>(options), nullptr, nullptr)
                          : nullptr;
  GDALClose(shade);
  std::error_code ec;
  fs::remove(tmp, ec);
  if (!file) throw IoError(path, std::string("GDAL COG write failed: ") + CPLGetLastErrorMsg());
  GDALClose(file);
  out.Commit();
}

cv::Mat ReadRasterOverview(const std::string& path, int band, int max_size) {
  GDALDataset* ds = OpenGeoreferenced(path);
  const int width = ds->GetRasterXSize(), height = ds->GetRasterYSize();
  const double scale = std::min(1.0, static_cast<double>(max_size) / std::max(width, height));
  const int w = std::max(1, static_cast<int>(std::lround(width * scale))),
            h = std::max(1, static_cast<int>(std::lround(height * scale)));
  cv::Mat m(h, w, CV_32F);
  GDALRasterIOExtraArg extra;
  INIT_RASTERIO_EXTRA_ARG(extra);
  extra.eResampleAlg = GRIORA_Average;
  GDALRasterBand* b = band >= 1 && band <= ds->GetRasterCount() ? ds->GetRasterBand(band) : nullptr;
  const CPLErr err =
      b ? b->RasterIO(GF_Read, 0, 0, width, height, m.ptr<float>(), w, h, GDT_Float32, 0, 0, &extra) : CE_Failure;
  int has_nodata = 0;
  const double nodata = b ? b->GetNoDataValue(&has_nodata) : 0;
  GDALClose(ds);
  if (err != CE_None) throw IoError(path, std::string("GDAL read failed: ") + CPLGetLastErrorMsg());
  if (has_nodata && !std::isnan(nodata)) m.setTo(std::nan(""), m == static_cast<float>(nodata));
  return m;
}

namespace {
std::string Wkt(int epsg, bool esri) {
  OGRSpatialReference srs;
  if (srs.importFromEPSG(epsg) != OGRERR_NONE) throw Error("unknown EPSG code " + std::to_string(epsg));
  if (esri) srs.morphToESRI();
  const char* const wkt2[] = {"FORMAT=WKT2_2019", nullptr};
  const char* const wkt1[] = {"FORMAT=WKT1_ESRI", nullptr};
  char* text = nullptr;
  if (srs.exportToWkt(&text, esri ? wkt1 : wkt2) != OGRERR_NONE || !text) {
    CPLFree(text);
    throw Error("GDAL cannot write EPSG:" + std::to_string(epsg) + " as WKT");
  }
  std::string out(text);
  CPLFree(text);
  return out;
}
}  // namespace

std::string CrsWkt(int epsg) { return Wkt(epsg, false); }
std::string EsriWkt(int epsg) { return Wkt(epsg, true); }

int RasterEpsg(const std::string& path) {
  RegisterGdal();
  auto* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!ds) throw IoError(path, "GDAL cannot open it as a raster");
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  const char* code = srs ? srs->GetAuthorityCode(nullptr) : nullptr;
  const int epsg = code ? std::atoi(code) : 0;
  GDALClose(ds);
  return epsg;
}

cv::Vec4d RasterExtent(const std::string& path, int epsg) {
  GDALDataset* src = OpenGeoreferenced(path);
  double gt[6];
  src->GetGeoTransform(gt);
  const int w = src->GetRasterXSize(), h = src->GetRasterYSize();
  OGRSpatialReference target;
  target.importFromEPSG(epsg);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  OGRSpatialReference source(*src->GetSpatialRef());
  source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  GDALClose(src);
  std::unique_ptr<OGRCoordinateTransformation> t(OGRCreateCoordinateTransformation(&source, &target));
  if (!t) throw InputError(path, 0, "no transformation from its CRS to EPSG:" + std::to_string(epsg));
  cv::Vec4d box(1e300, 1e300, -1e300, -1e300);
  // The edges, sampled: a reprojected rectangle's sides bend.
  for (int k = 0; k <= 20; ++k) {
    for (int side = 0; side < 4; ++side) {
      const double f = k / 20.0;
      double px = side == 0 ? f * w : side == 1 ? w : side == 2 ? (1 - f) * w : 0;
      double py = side == 0 ? 0 : side == 1 ? f * h : side == 2 ? h : (1 - f) * h;
      double x = gt[0] + px * gt[1] + py * gt[2], y = gt[3] + px * gt[4] + py * gt[5];
      if (!t->Transform(1, &x, &y)) throw InputError(path, 0, "cannot transform its corners");
      box[0] = std::min(box[0], x);
      box[1] = std::min(box[1], y);
      box[2] = std::max(box[2], x);
      box[3] = std::max(box[3], y);
    }
  }
  return box;
}

GeoRaster ReadGeoTiffWindow(const std::string& path, const cv::Rect& window, cv::Size* size_out) {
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
  r.cell_size_m = gt[1];
  r.x0 = gt[0] + window.x * gt[1];
  r.y0 = gt[3] - window.y * gt[1];
  const char* code = srs->GetAuthorityCode(nullptr);
  r.epsg = code ? std::atoi(code) : 0;
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  if (size_out) *size_out = cv::Size(w, h);
  const cv::Rect inside = window & cv::Rect(0, 0, w, h);
  for (int b = 1; b <= ds->GetRasterCount(); ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    r.band_names.push_back(band->GetDescription());
    if (window.width <= 0 || window.height <= 0) continue;
    cv::Mat m(window.height, window.width, CV_32F, cv::Scalar(std::nan("")));
    if (inside.width > 0 && inside.height > 0) {
      cv::Mat part(inside.height, inside.width, CV_32F);
      if (band->RasterIO(GF_Read, inside.x, inside.y, inside.width, inside.height, part.ptr<float>(), inside.width,
                         inside.height, GDT_Float32, 0, 0) != CE_None) {
        GDALClose(ds);
        throw IoError(path, "read error in band " + std::to_string(b));
      }
      int has_nodata = 0;
      const double nodata = band->GetNoDataValue(&has_nodata);
      if (has_nodata && !std::isnan(nodata)) part.setTo(std::nan(""), part == static_cast<float>(nodata));
      part.copyTo(m(inside - window.tl()));
    }
    r.bands.push_back(m);
  }
  GDALClose(ds);
  return r;
}

GeoRaster ReadGeoTiffHeader(const std::string& path, cv::Size* size) {
  return ReadGeoTiffWindow(path, cv::Rect(0, 0, 0, 0), size);
}

GeoRaster ReadGeoTiff(const std::string& path) {
  cv::Size size;
  ReadGeoTiffHeader(path, &size);
  return ReadGeoTiffWindow(path, cv::Rect(0, 0, size.width, size.height));
}

}  // namespace seamap
