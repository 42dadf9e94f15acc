// The images checked at ingest, decoded whole: a bad mission stops the run
// before any job starts, naming the image and its index line.
#include <atomic>
#include <cstdint>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <fmt/format.h>
#include <gdal_priv.h>

#include "seamap/core/error.h"
#include "seamap/core/parallel.h"
#include "seamap/core/progress.h"
#include "sources.h"

namespace seamap::ingest {
namespace {

// GDAL's errors on this thread, quiet, the last one kept for the message;
// opening an image does not list its folder (which would make a survey's
// checks quadratic in its images).
class QuietGdal {
 public:
  QuietGdal() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
    CPLSetThreadLocalConfigOption("GDAL_DISABLE_READDIR_ON_OPEN", "EMPTY_DIR");
  }
  ~QuietGdal() {
    CPLSetThreadLocalConfigOption("GDAL_DISABLE_READDIR_ON_OPEN", nullptr);
    CPLPopErrorHandler();
  }
  QuietGdal(const QuietGdal&) = delete;
  QuietGdal& operator=(const QuietGdal&) = delete;
  static std::string Last() {
    const std::string m = CPLGetLastErrorMsg();
    return m.empty() ? "" : " (" + m + ")";
  }
};

// An image's pixels: their hash (to tell two identical pictures) and whether
// they are all the same (a blank frame, which a pair may have twice).
struct Pixels {
  size_t hash = 0;
  bool uniform = false;
};
// `bytes`: band after band (`plane` bytes each), samples of `sample` bytes.
Pixels Summarise(const std::vector<unsigned char>& bytes, size_t plane, size_t sample) {
  Pixels p;
  p.hash = std::hash<std::string_view>()(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  p.uniform = true;
  for (size_t band = 0; band + plane <= bytes.size() && p.uniform; band += plane) {
    // Uniform: each sample equals the next one.
    p.uniform = std::memcmp(bytes.data() + band, bytes.data() + band + sample, plane - sample) == 0;
  }
  return p;
}

// libjpeg reports a file cut short only as a warning (and fills grey rows);
// other warnings (extraneous bytes before a marker) are harmless.
bool Truncated(const std::string& message) {
  return message.find("Premature end") != std::string::npos || message.find("truncated") != std::string::npos;
}

// The image at `path`: "" when it is good (with its pixels' summary when
// `decode`), else why not. Only the PNG, JPEG and GeoTIFF drivers may open it
// (a VRT or a network path in disguise is not an image).
std::string Check(const std::string& path, const PinholeCamera& cam, const std::string& camera, bool decode,
                  Pixels* pixels) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return "image missing";
  if (!fs::is_regular_file(path, ec)) return "not a regular file (a FIFO, socket or device): not read";
  const QuietGdal quiet;
  static const char* const kDrivers[] = {"PNG", "JPEG", "GTiff", nullptr};
  GDALDataset* ds = static_cast<GDALDataset*>(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, kDrivers, nullptr, nullptr));
  if (!ds) return "unreadable image (not a PNG, JPEG or TIFF that GDAL can open)" + QuietGdal::Last();
  struct Close {
    GDALDataset* ds;
    ~Close() { GDALClose(ds); }
  } close{ds};
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize(), bands = ds->GetRasterCount();
  if (w != cam.width || h != cam.height) {
    return fmt::format("image is {}x{}, the calibration expects {}x{} for the {} camera", w, h, cam.width, cam.height,
                       camera);
  }
  if (bands < 1 || bands > 4) return fmt::format("{} bands: expected 1 or 2 (grey), 3 or 4 (colour)", bands);
  const GDALDataType type = ds->GetRasterBand(1)->GetRasterDataType();
  if (type != GDT_Byte && type != GDT_UInt16) {
    return fmt::format("{} pixels: expected 8- or 16-bit unsigned integers", GDALGetDataTypeName(type));
  }
  if (!decode) return "";
  const int bytes = GDALGetDataTypeSizeBytes(type);
  std::vector<unsigned char> data(static_cast<size_t>(w) * h * bands * bytes);
  const CPLErr read = ds->RasterIO(GF_Read, 0, 0, w, h, data.data(), w, h, type, bands, nullptr, 0, 0, 0, nullptr);
  if (read != CE_None || CPLGetLastErrorType() >= CE_Failure ||
      (CPLGetLastErrorType() == CE_Warning && Truncated(CPLGetLastErrorMsg()))) {
    return "the image does not decode (truncated or corrupted)" + QuietGdal::Last();
  }
  *pixels = Summarise(data, static_cast<size_t>(w) * h * bytes, bytes);
  return "";
}

}  // namespace

void CheckImages(const Survey& survey, int threads, bool decode) {
  GDALAllRegister();
  const size_t n = survey.pairs.size();
  struct Problem {
    std::string path, why;
    bool ring = false;  // an image of the camera ring's row, not of the pair
  };
  std::vector<std::optional<Problem>> problems(n);  // per pair, its first
  std::atomic<size_t> first_bad{n};                 // no need to look past it
  Progress progress(decode ? "decode images" : "check images", std::max<int64_t>(1, static_cast<int64_t>(n)));
  ParallelFor(static_cast<int>(n), ThreadCount(threads), [&](int i, int) {
    progress.Tick();
    if (static_cast<size_t>(i) > first_bad) return;
    const ImagePair& pair = survey.pairs[i];
    std::optional<Problem>& problem = problems[i];
    auto check = [&](const std::string& path, const PinholeCamera& cam, const std::string& camera, bool ring,
                     Pixels* pixels) {
      if (problem) return;
      std::string why = Check(path, cam, camera, decode, pixels);
      if (!why.empty()) problem = Problem{path, std::move(why), ring};
    };
    Pixels left, right, ring;
    check(pair.left, survey.rig.stereo.left, "left", false, &left);
    check(pair.right, survey.rig.stereo.right, "right", false, &right);
    if (decode && !problem && left.hash == right.hash && !(left.uniform && right.uniform)) {
      problem = Problem{pair.right, "the right image is the same picture as the left, " + pair.left, false};
    }
    if (static_cast<size_t>(i) < survey.ring_frames.size()) {
      for (size_t c = 0; c < survey.ring.size(); ++c) {
        check(survey.ring_frames[i].images[c], survey.ring[c].camera, "ring " + std::to_string(c), true, &ring);
      }
    }
    if (problem) {
      size_t seen = first_bad;
      while (static_cast<size_t>(i) < seen && !first_bad.compare_exchange_weak(seen, i)) {
      }
    }
  });
  for (size_t i = 0; i < n; ++i) {
    if (!problems[i]) continue;
    const Problem& p = *problems[i];
    const std::string& source = p.ring ? survey.ring_source : survey.pair_source;
    const long line = p.ring ? survey.ring_lines[i] : survey.pair_lines[i];
    throw InputError(p.path, 0, p.why + (line > 0 ? fmt::format(" (listed at {}:{})", source, line) : ""));
  }
}

}  // namespace seamap::ingest
