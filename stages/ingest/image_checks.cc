// The images checked at ingest, decoded whole: a bad image is named with its
// index line and why (the policy, skip its pair or stop, is ingest's).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <fmt/format.h>
#include <gdal_priv.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <spdlog/spdlog.h>

#include "seamap/camera/stereo_rig.h"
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

// An image's pixels, band after band, as decoded.
struct Decoded {
  std::vector<unsigned char> bytes;
  int width = 0, height = 0, bands = 0;
  int sample = 1;        // bytes per sample: 1 or 2
  int full_scale = 255;  // the largest value a sample can take

  // The bands that carry the picture: an alpha band (grey + alpha, RGBA) does not.
  int PictureBands() const { return bands == 2 || bands == 4 ? bands - 1 : bands; }
  // Samples of the picture bands (band-sequential: they come first).
  size_t PictureSamples() const { return static_cast<size_t>(width) * height * PictureBands(); }
};

// libjpeg reports a file cut short only as a warning (and fills grey rows);
// other warnings (extraneous bytes before a marker) are harmless.
bool Truncated(const std::string& message) {
  return message.find("Premature end") != std::string::npos || message.find("truncated") != std::string::npos;
}

// The full scale of 16-bit samples: the sensor's bit depth when the file
// says it (NBITS), else 12 bits when no sample exceeds 4095 (a 12-bit camera
// in a 16-bit container), else 16.
int FullScale16(GDALRasterBand* band, const Decoded& d) {
  if (const char* nbits = band->GetMetadataItem("NBITS", "IMAGE_STRUCTURE")) {
    const int bits = std::atoi(nbits);
    if (bits >= 8 && bits <= 16) return (1 << bits) - 1;
  }
  const auto* s = reinterpret_cast<const uint16_t*>(d.bytes.data());
  const uint16_t max = *std::max_element(s, s + d.PictureSamples());
  return max <= 4095 ? 4095 : 65535;
}

// The image at `path`: "" when it is good (decoded into `out` when `decode`),
// else why not. Only the PNG, JPEG and GeoTIFF drivers may open it (a VRT or
// a network path in disguise is not an image).
std::string Read(const std::string& path, const PinholeCamera& cam, const std::string& camera, bool decode,
                 Decoded* out) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return "image missing";
  if (const std::string why = NotAnInputFile(path); !why.empty()) return why;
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
  out->width = w;
  out->height = h;
  out->bands = bands;
  out->sample = GDALGetDataTypeSizeBytes(type);
  out->bytes.resize(static_cast<size_t>(w) * h * bands * out->sample);
  const CPLErr read =
      ds->RasterIO(GF_Read, 0, 0, w, h, out->bytes.data(), w, h, type, bands, nullptr, 0, 0, 0, nullptr);
  if (read != CE_None || CPLGetLastErrorType() >= CE_Failure ||
      (CPLGetLastErrorType() == CE_Warning && Truncated(CPLGetLastErrorMsg()))) {
    return "the image does not decode (truncated or corrupted)" + QuietGdal::Last();
  }
  out->full_scale = out->sample == 1 ? 255 : FullScale16(ds->GetRasterBand(1), *out);
  return "";
}

template <typename T>
uint32_t SampleAt(const Decoded& d, size_t k) {
  return reinterpret_cast<const T*>(d.bytes.data())[k];
}

// "" or why the image carries no picture: blank (its 1st to 99th percentile
// spread below `blank_contrast` of full scale: a failed strobe, a lens cap)
// or saturated (more than `saturated_fraction` of its samples at full scale).
// Every 7th sample is counted (all bands, as 7 is prime to their sizes).
std::string Content(const Decoded& d, const ImageLimits& limits) {
  std::vector<uint32_t> histogram(static_cast<size_t>(d.full_scale) + 1, 0);
  const size_t samples = d.PictureSamples();
  size_t counted = 0;
  for (size_t k = 0; k < samples; k += 7, ++counted) {
    const uint32_t v =
        d.sample == 1 ? SampleAt<uint8_t>(d, k) : std::min<uint32_t>(SampleAt<uint16_t>(d, k), d.full_scale);
    ++histogram[v];
  }
  auto percentile = [&](double q) {
    const double target = q * counted;
    double cumulative = 0;
    for (size_t v = 0; v < histogram.size(); ++v) {
      cumulative += histogram[v];
      if (cumulative > target) return static_cast<int>(v);
    }
    return d.full_scale;
  };
  const int lo = percentile(0.01), hi = percentile(0.99);
  // Saturated: at 98 % of full scale or more (a black-level offset, JPEG
  // whites at 253, 12 bits in the top of 16 never reach full scale itself).
  size_t at_top = 0;
  for (size_t v = static_cast<size_t>(std::ceil(0.98 * d.full_scale)); v < histogram.size(); ++v) at_top += histogram[v];
  const double saturated = static_cast<double>(at_top) / counted;
  if (saturated > limits.saturated_fraction) {
    return fmt::format(
        "saturated frame: {:.0f} % of its pixels at 98 % of full scale or more (more than ingest.saturated_fraction "
        "{:.0f} %)",
        100 * saturated, 100 * limits.saturated_fraction);
  }
  if (hi - lo < limits.blank_contrast * d.full_scale) {
    return fmt::format(
        "blank frame: 98 % of its pixels within {} of {} levels, {} to {} (ingest.blank_contrast "
        "{:.1f} % of full scale)",
        hi - lo, d.full_scale + 1, lo, hi, 100 * limits.blank_contrast);
  }
  return "";
}

// An 8-bit picture of a decoded image at half size for the sparse epipolar
// check: its only band, or the green one of a colour image (the sharpest
// underwater, and the one a Bayer sensor samples most).
cv::Mat Grey(const Decoded& d) {
  const int band = d.bands >= 3 ? 1 : 0;
  const size_t plane = static_cast<size_t>(d.width) * d.height * d.sample;
  const cv::Mat full(d.height, d.width, d.sample == 1 ? CV_8U : CV_16U,
                     const_cast<unsigned char*>(d.bytes.data()) + band * plane);
  cv::Mat half, grey;
  cv::resize(full, half, cv::Size(d.width / 2, d.height / 2), 0, 0, cv::INTER_AREA);
  if (d.sample == 1) return half;
  half.convertTo(grey, CV_8U, 255.0 / d.full_scale);
  return grey;
}

// The rig's rectification, for the epipolar check: a raw pixel's rectified
// coordinates.
struct Epipolar {
  const StereoRig& rig;
  StereoRectification rect;
  Eigen::Matrix3d r1, r2;

  explicit Epipolar(const StereoRig& r) : rig(r), rect(ComputeRectification(r)) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        r1(i, j) = rect.R1.at<double>(i, j);
        r2(i, j) = rect.R2.at<double>(i, j);
      }
    }
  }
  std::vector<Eigen::Vector2d> Rectified(const PinholeCamera& cam, const Eigen::Matrix3d& r,
                                         const std::vector<Eigen::Vector2d>& raw) const {
    std::vector<Eigen::Vector2d> out = cam.UndistortMany(raw);
    for (Eigen::Vector2d& p : out) {
      const Eigen::Vector3d q = r * Eigen::Vector3d(p.x(), p.y(), 1.0);
      p = Eigen::Vector2d(rect.rectified.fx * q.x() / q.z() + rect.rectified.cx,
                          rect.rectified.fy * q.y() / q.z() + rect.rectified.cy);
    }
    return out;
  }
};

// "" or why the two images of a pair do not show the same scene from the
// rig's two cameras: corners of the left image (at half size) tracked into
// the right (KLT) should land on their epipolar lines, in front of the rig.
// Too few corners (a featureless seafloor) is no verdict.
// The fraction counts every corner found: one that does not track (into
// noise, say) counts against the match. `range_m`: the median range of the
// matched corners in front of the rig (along the rectified left camera's
// axis), left NaN without a verdict.
std::string EpipolarMismatch(const Decoded& left, const Decoded& right, const Epipolar& epipolar,
                             const ImageLimits& limits, double* range_m) {
  if (left.width < 64 || left.height < 64) return "";  // too small for a verdict
  const cv::Mat l = Grey(left), r = Grey(right);
  // Half-size pixel centres to full size (the exact ratio: odd sizes round down).
  const double sx = static_cast<double>(left.width) / l.cols, sy = static_cast<double>(left.height) / l.rows;
  std::vector<cv::KeyPoint> keys;
  cv::FAST(l, keys, 20, true);
  constexpr size_t kCorners = 150, kMinCorners = 20;
  if (keys.size() < kMinCorners) return "";
  cv::KeyPointsFilter::retainBest(keys, kCorners);
  std::vector<cv::Point2f> from, to;
  cv::KeyPoint::convert(keys, from);
  std::vector<unsigned char> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(l, r, from, to, status, error, cv::Size(15, 15), 4);
  std::vector<Eigen::Vector2d> raw_l, raw_r;
  for (size_t k = 0; k < from.size(); ++k) {
    if (!status[k]) continue;
    raw_l.emplace_back(sx * (from[k].x + 0.5) - 0.5, sy * (from[k].y + 0.5) - 0.5);
    raw_r.emplace_back(sx * (to[k].x + 0.5) - 0.5, sy * (to[k].y + 0.5) - 0.5);
  }
  const std::vector<Eigen::Vector2d> rl = epipolar.Rectified(epipolar.rig.left, epipolar.r1, raw_l);
  const std::vector<Eigen::Vector2d> rr = epipolar.Rectified(epipolar.rig.right, epipolar.r2, raw_r);
  size_t on_line = 0, behind = 0;
  std::vector<double> ranges;
  const double fb = epipolar.rect.rectified.fx * epipolar.rig.BaselineM();
  for (size_t k = 0; k < rl.size(); ++k) {
    if (std::abs(rl[k].y() - rr[k].y()) > limits.epipolar_tolerance_px) continue;
    ++on_line;
    const double disparity = rl[k].x() - rr[k].x();
    if (disparity < -limits.epipolar_tolerance_px) ++behind;
    if (disparity > 1.0) ranges.push_back(fb / disparity);
  }
  // Of the corners found: one that does not track is no match either.
  const double fraction = static_cast<double>(on_line) / from.size();
  if (fraction < limits.min_epipolar_fraction) {
    return fmt::format(
        "the pair does not match: {} of {} corners of the left image tracked into the right onto "
        "their epipolar lines, within {} px (ingest.min_epipolar_fraction {:.0f} %): the right image "
        "is of another moment or camera, or the calibration is not the rig's",
        on_line, from.size(), limits.epipolar_tolerance_px, 100 * limits.min_epipolar_fraction);
  }
  if (behind > on_line / 2) {
    return fmt::format(
        "the pair is swapped: {} of {} matched corners have negative disparity (left and right "
        "images exchanged?)",
        behind, on_line);
  }
  if (ranges.size() >= kMinCorners) {
    std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
    *range_m = ranges[ranges.size() / 2];
  }
  return "";
}

// InputError naming the calibration when the pairs' stereo ranges (`range_m`,
// NaN where unknown) disagree with the ranges their navigation's altitude
// predicts: the camera's axis meeting a flat seafloor at the vehicle's
// depth plus its altitude. The median ratio over the pairs that have both
// (at least five, looking down by more than 30 degrees) must be within
// `max_ratio` of 1 either way.
void CheckStereoScale(const Survey& survey, const std::vector<double>& range_m, double max_ratio) {
  struct Ratio {
    double ratio;
    size_t pair;
    double stereo, predicted;
  };
  std::vector<Ratio> ratios;
  for (size_t i = 0; i < survey.pairs.size() && i < survey.priors.size(); ++i) {
    const PosePrior& p = survey.priors[i];
    if (!std::isfinite(range_m[i]) || !p.has_prior || !(p.altitude_m > 0)) continue;
    const Rigid3 vehicle = p.WorldFromVehicle();
    const Rigid3 camera = vehicle * survey.pairs[i].VehicleFromCamera(survey.rig.vehicle_from_camera);
    const double down = (camera.rotation * Eigen::Vector3d::UnitZ()).z();
    const double predicted = (vehicle.translation.z() + p.altitude_m - camera.translation.z()) / down;
    if (down < 0.5 || !(predicted > 0)) continue;
    ratios.push_back({range_m[i] / predicted, i, range_m[i], predicted});
  }
  constexpr size_t kMinPairs = 5;
  if (max_ratio <= 0 || ratios.size() < kMinPairs) return;
  const auto mid = ratios.begin() + ratios.size() / 2;
  std::nth_element(ratios.begin(), mid, ratios.end(), [](const Ratio& a, const Ratio& b) { return a.ratio < b.ratio; });
  spdlog::info("stereo ranges are {:.2f} times the navigation's altitude predicts (median of {} pairs)", mid->ratio,
               ratios.size());
  if (mid->ratio <= max_ratio && mid->ratio >= 1 / max_ratio) return;
  const long line = mid->pair < survey.pair_lines.size() ? survey.pair_lines[mid->pair] : 0;
  throw InputError(
      survey.rig_source.string(), 0,
      fmt::format("the stereo ranges are {:.3g} times what the navigation's altitude predicts (the median of {} "
                  "pairs, beyond ingest.max_range_ratio {:g}; for example {}{}: {:.3g} m by stereo, {:.3g} m by "
                  "altitude): is the baseline (T) or the focal length in another unit, or the altitude?",
                  mid->ratio, ratios.size(), max_ratio, survey.pairs[mid->pair].left,
                  line > 0 ? fmt::format(" ({}:{})", survey.pair_source, line) : "", mid->stereo, mid->predicted));
}

}  // namespace

std::vector<BadPair> CheckImages(const Survey& survey, int threads, const ImageLimits& limits) {
  GDALAllRegister();
  const size_t n = survey.pairs.size();
  std::vector<std::optional<BadPair>> problems(n);  // per pair, its first
  std::atomic<size_t> first_bad{n};                 // with stop_at_first, no need to look past it
  const std::optional<Epipolar> epipolar = limits.decode && limits.min_epipolar_fraction > 0
                                               ? std::make_optional<Epipolar>(survey.rig.stereo)
                                               : std::nullopt;
  std::vector<double> range_m(n, NAN);
  Progress progress(limits.decode ? "decode images" : "check images", std::max<int64_t>(1, static_cast<int64_t>(n)));
  ParallelFor(static_cast<int>(n), ThreadCount(threads), [&](int i, int) {
    progress.Tick();
    if (limits.stop_at_first && static_cast<size_t>(i) > first_bad) return;
    const ImagePair& pair = survey.pairs[i];
    std::optional<BadPair>& problem = problems[i];
    auto check = [&](const std::string& path, const PinholeCamera& cam, const std::string& camera, bool ring,
                     Decoded* pixels) {
      if (problem) return;
      std::string why = Read(path, cam, camera, limits.decode, pixels);
      if (why.empty() && limits.decode) why = Content(*pixels, limits);
      if (!why.empty()) problem = BadPair{static_cast<size_t>(i), path, std::move(why), ring};
    };
    Decoded left, right, ring;
    check(pair.left, survey.rig.stereo.left, "left", false, &left);
    check(pair.right, survey.rig.stereo.right, "right", false, &right);
    if (limits.decode && !problem) {
      if (left.bytes == right.bytes) {
        problem = BadPair{static_cast<size_t>(i), pair.right,
                          "the right image is the same picture as the left, " + pair.left, false};
      } else if (epipolar) {
        std::string why = EpipolarMismatch(left, right, *epipolar, limits, &range_m[i]);
        if (!why.empty()) problem = BadPair{static_cast<size_t>(i), pair.right, std::move(why), false};
      }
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
  if (epipolar) CheckStereoScale(survey, range_m, limits.max_range_ratio);
  std::vector<BadPair> bad;
  for (std::optional<BadPair>& p : problems) {
    if (!p) continue;
    const std::string& source = p->ring ? survey.ring_source : survey.pair_source;
    const long line = p->ring ? survey.ring_lines[p->pair] : survey.pair_lines[p->pair];
    if (line > 0) p->why += fmt::format(" (listed at {}:{})", source, line);
    bad.push_back(std::move(*p));
  }
  return bad;
}

}  // namespace seamap::ingest
