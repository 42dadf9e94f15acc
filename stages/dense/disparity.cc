#include "seamap/dense/disparity.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/core/options.h"

namespace seamap {

namespace {

bool CheckDisparityRules(const DisparityOptions& o, std::string* why) {
  if (o.num_disparities % 16 != 0) {
    *why = "num_disparities: expected a multiple of 16, found " + std::to_string(o.num_disparities);
    return false;
  }
  if (!(o.p2 > o.p1)) {
    *why = "p2: expected > p1 (" + FormatOptionNumber(o.p1, false) + "), found " + FormatOptionNumber(o.p2, false);
    return false;
  }
  return true;
}

}  // namespace

const OptionTable& DisparityOptions::Table() {
  static const OptionTable table = OptionTable("dense", "the dense matcher: semi-global matching of a rectified pair", {
      {"min_disparity", &DisparityOptions::min_disparity, "px", Range(), 0, "smallest disparity searched"},
      {"num_disparities", &DisparityOptions::num_disparities, "px", Range::Closed(16, 1024), 64,
       "disparities searched, a multiple of 16"},
      {"block_size", &DisparityOptions::block_size, "px", Range::Closed(1, 11).Odd(), 3, "matching window"},
      {"mode", &DisparityOptions::mode, "", Choices{"sgbm", "hh", "3way"}, "3way",
       "semi-global paths: sgbm (5), hh (8) or 3way"},
      {"p1", &DisparityOptions::p1, "", Range::Above(0), 8,
       "smoothness penalty of 1 px jumps per channel and window pixel (P1 = p1 * cn * block^2)"},
      {"p2", &DisparityOptions::p2, "", Range::Above(0), 32,
       "smoothness penalty of larger jumps per channel and window pixel, above p1"},
      {"uniqueness", &DisparityOptions::uniqueness, "%", Range::Closed(0, 100), 30,
       "margin of the best matching cost over the second best"},
      {"lr_check", &DisparityOptions::lr_check, "", Choices{"sgbm", "full"}, "sgbm",
       "left-right consistency: sgbm (SGBM's own check in its one pass: the right view's disparities from the same "
       "costs, whole px, lr_max_diff_px rounded up and at least 1) or full (a second SGBM pass on the mirrored pair, "
       "subpixel: twice the time; Middlebury cones bad-2 1.69 -> 1.26 %, density 95.1 -> 92.7 %)"},
      {"lr_max_diff_px", &DisparityOptions::lr_max_diff_px, "px", Range::Above(0), 1,
       "left-right disagreement allowed (sgbm rounds it up)"},
      {"speckle_window", &DisparityOptions::speckle_window, "px", Range::AtLeast(0), 400,
       "connected regions smaller than this are removed (0: off)"},
      {"speckle_range_px", &DisparityOptions::speckle_range_px, "px", Range::Above(0), 1,
       "disparity variation within a connected region"},
      {"fill_gaps_px", &DisparityOptions::fill_gaps_px, "px", Range::AtLeast(0), 0,
       "row gaps up to this wide (after the checks) take the smaller disparity at their ends, the background's as "
       "an occlusion's would be (0: off)"},
      {"subpixel_iterations", &DisparityOptions::subpixel_iterations, "", Range::Closed(0, 20), 1,
       "Lucas-Kanade subpixel refinement iterations of each disparity along the row, brightness offset removed; a "
       "disparity moved more than 1 px from SGBM's is dropped (0: SGBM's parabola fit only; more iterations add "
       "noise, each pixel following its window's mean; tiny survey DEM: RMS 16.6 -> 12.5 mm, 2 and 3 iterations "
       "13.7 and 15.0 mm)"},
      {"subpixel_window", &DisparityOptions::subpixel_window, "px", Range::Closed(3, 21).Odd(), 11,
       "subpixel refinement window"},
      {"preset", &DisparityOptions::preset, "", Choices{"seamap", "opencv"}, "seamap",
       "seamap (these options) or opencv (OpenCV's StereoSGBM as its stereo_match sample sets it: block 3, P1 8 cn "
       "9, P2 32 cn 9, pre-filter cap 63, uniqueness 10, speckle 100 / 32 px, disp12MaxDiff 1, 5 paths; the "
       "benchmarks' reference)"},
  }).CrossCheck(CheckDisparityRules);
  return table;
}

DisparityOptions::DisparityOptions() { Table().SetDefaults(this); }
bool DisparityOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

cv::Ptr<cv::StereoSGBM> Matcher(const DisparityOptions& o, int channels) {
  if (o.preset == "opencv") {
    const int w = 3;
    auto m = cv::StereoSGBM::create(o.min_disparity, o.num_disparities, w, 8 * channels * w * w, 32 * channels * w * w,
                                    1, 63, 10, 100, 32, cv::StereoSGBM::MODE_SGBM);
    return m;
  }
  const int w = o.block_size;
  const int mode = o.mode == "hh" ? cv::StereoSGBM::MODE_HH
                   : o.mode == "3way" ? cv::StereoSGBM::MODE_SGBM_3WAY
                                      : cv::StereoSGBM::MODE_SGBM;
  // The speckle filter is ours (in float disparities). SGBM's own
  // left-right check is always on (OpenCV takes 1 px for anything smaller);
  // lr_check "full" adds ours.
  const int disp12 = std::max(1, static_cast<int>(std::ceil(o.lr_max_diff_px)));
  return cv::StereoSGBM::create(o.min_disparity, o.num_disparities, w, static_cast<int>(o.p1 * channels * w * w),
                                static_cast<int>(o.p2 * channels * w * w), disp12, 63, o.uniqueness, 0, 0, mode);
}

// SGBM's fixed-point output (16 x px) as float px, NaN where invalid.
cv::Mat ToFloat(const cv::Mat& fixed, int min_disparity) {
  cv::Mat out(fixed.size(), CV_32F);
  for (int y = 0; y < fixed.rows; ++y) {
    const int16_t* f = fixed.ptr<int16_t>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < fixed.cols; ++x) o[x] = f[x] < 16 * min_disparity ? kNaN : f[x] / 16.0f;
  }
  return out;
}

// Lucas-Kanade along the rows: each disparity moves to the least squared
// difference between its left window and the right image shifted by it,
// with the window's brightness offset removed; invalid neighbours carry no
// weight. Sets each disparity's 1-sigma from the residuals of the last
// linearisation's fit, and its window's RMS gradient.
void RefineSubpixel(const cv::Mat& left, const cv::Mat& right, int iterations, int window, cv::Mat* d,
                    cv::Mat* sigma_out, cv::Mat* texture_out) {
  cv::Mat l, r, rx;
  if (left.channels() == 3) {
    cv::cvtColor(left, l, cv::COLOR_BGR2GRAY);
    cv::cvtColor(right, r, cv::COLOR_BGR2GRAY);
  } else {
    l = left;
    r = right;
  }
  l.convertTo(l, CV_32F);
  r.convertTo(r, CV_32F);
  cv::Sobel(r, rx, CV_32F, 1, 0, 3, 0.125);
  const int rows = d->rows, cols = d->cols;
  const cv::Mat initial = d->clone();
  cv::Mat map_x(d->size(), CV_32F), map_y(d->size(), CV_32F);
  for (int y = 0; y < rows; ++y) {
    float* my = map_y.ptr<float>(y);
    for (int x = 0; x < cols; ++x) my[x] = static_cast<float>(y);
  }
  // Per pixel: mask, g, r, g^2, g r, r^2 (window sums by one box filter).
  constexpr int kTerms = 6;
  cv::Mat terms(d->size(), CV_32FC(kTerms)), sums, warped, gradient;
  cv::Mat sigma(d->size(), CV_32F, cv::Scalar(kNaN)), texture(d->size(), CV_32F, cv::Scalar(kNaN));
  for (int it = 0; it < iterations; ++it) {
    for (int y = 0; y < rows; ++y) {
      float* mx = map_x.ptr<float>(y);
      const float* dp = d->ptr<float>(y);
      for (int x = 0; x < cols; ++x) mx[x] = std::isnan(dp[x]) ? static_cast<float>(x) : x - dp[x];
    }
    // Cubic: linear interpolation low-passes the right image at half-pixel
    // shifts and pulls the disparities towards whole pixels.
    cv::remap(r, warped, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    cv::remap(rx, gradient, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    for (int y = 0; y < rows; ++y) {
      const float *dp = d->ptr<float>(y), *lp = l.ptr<float>(y), *wp = warped.ptr<float>(y),
                  *gp = gradient.ptr<float>(y);
      float* t = terms.ptr<float>(y);
      for (int x = 0; x < cols; ++x, t += kTerms) {
        if (std::isnan(dp[x])) {
          std::fill(t, t + kTerms, 0.f);
          continue;
        }
        const float g = gp[x], res = lp[x] - wp[x];
        t[0] = 1.f;
        t[1] = g;
        t[2] = res;
        t[3] = g * g;
        t[4] = g * res;
        t[5] = res * res;
      }
    }
    cv::boxFilter(terms, sums, CV_32F, cv::Size(window, window), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    const bool last = it + 1 == iterations;
    for (int y = 0; y < rows; ++y) {
      float* dp = d->ptr<float>(y);
      float* sp = sigma.ptr<float>(y);
      float* tp = texture.ptr<float>(y);
      const float* sm = sums.ptr<float>(y);
      for (int x = 0; x < cols; ++x, sm += kTerms) {
        if (std::isnan(dp[x])) continue;
        const double n = sm[0];
        if (n < 3) continue;
        // Sums over the window with the offset removed.
        const double g2 = sm[3] - double(sm[1]) * sm[1] / n;
        const double gr = sm[4] - double(sm[1]) * sm[2] / n;
        if (g2 < 1e-6 * n) continue;
        // L(x) = R(x - d - delta) ~ Rw - G delta.
        dp[x] += static_cast<float>(std::clamp(-gr / g2, -0.5, 0.5));
        if (last) {
          // Residual variance after the fit (offset and shift: 2 dof) over the gradient energy.
          const double rr = sm[5] - double(sm[2]) * sm[2] / n - gr * gr / g2;
          sp[x] = static_cast<float>(std::sqrt(std::max(rr, 0.0) / std::max(1.0, n - 2) / g2));
          tp[x] = static_cast<float>(std::sqrt(g2 / n));
        }
      }
    }
  }
  for (int y = 0; y < rows; ++y) {
    float* dp = d->ptr<float>(y);
    float* sp = sigma.ptr<float>(y);
    float* tp = texture.ptr<float>(y);
    const float* ip = initial.ptr<float>(y);
    for (int x = 0; x < cols; ++x) {
      if (!std::isnan(dp[x]) && std::abs(dp[x] - ip[x]) > 1.0f) dp[x] = kNaN;
      if (std::isnan(dp[x])) sp[x] = tp[x] = kNaN;
    }
  }
  *sigma_out = sigma;
  *texture_out = texture;
}

}  // namespace

cv::Mat ComputeDisparity(const cv::Mat& left, const cv::Mat& right, const DisparityOptions& o,
                         DisparityConfidence* confidence) {
  if (left.empty() || right.empty() || left.size() != right.size() || left.type() != right.type()) {
    throw Error(fmt::format("disparity: the left and right images differ ({}x{} type {} vs {}x{} type {}): expected a "
                            "rectified pair of one size and type",
                            left.cols, left.rows, left.type(), right.cols, right.rows, right.type()));
  }
  if (left.depth() != CV_8U) throw Error("disparity: expected 8-bit images");
  const int channels = left.channels();
  if (o.preset == "opencv") {
    cv::Mat fixed;
    Matcher(o, channels)->compute(left, right, fixed);
    if (confidence) {
      confidence->sigma_px = cv::Mat(left.size(), CV_32F, cv::Scalar(kNaN));
      confidence->texture = confidence->sigma_px.clone();
      confidence->lr_difference_px = confidence->sigma_px.clone();
    }
    return ToFloat(fixed, o.min_disparity);
  }
  // SGBM leaves a left margin as wide as the disparity range unmatched; the
  // pair padded by that much (edge pixels repeated) lets every pixel whose
  // match lies inside the right image be matched (the left-right check
  // removes those whose match falls in the padding).
  const int pad = std::max(0, o.min_disparity + o.num_disparities);
  auto match = [&](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat ap, bp, out;
    cv::copyMakeBorder(a, ap, 0, 0, pad, 0, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(b, bp, 0, 0, pad, 0, cv::BORDER_REPLICATE);
    Matcher(o, channels)->compute(ap, bp, out);
    return ToFloat(out(cv::Rect(pad, 0, a.cols, a.rows)), o.min_disparity);
  };
  // The right view's disparity (for the left-right check): the same matcher
  // on the mirrored pair. The two run side by side (each one serial inside:
  // OpenCV runs a nested parallel loop serially), which on 2 cores beats
  // SGBM's own threading of each in turn.
  cv::Mat d, dr;
  const bool lr_check = o.lr_check == "full";
  cv::parallel_for_(cv::Range(0, lr_check ? 2 : 1), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      if (i == 0) {
        d = match(left, right);
      } else {
        cv::Mat lf, rf;
        cv::flip(right, lf, 1);
        cv::flip(left, rf, 1);
        cv::flip(match(lf, rf), dr, 1);
      }
    }
  });
  cv::Mat lr_difference(d.size(), CV_32F, cv::Scalar(kNaN));
  if (lr_check) {
    for (int y = 0; y < d.rows; ++y) {
      float* l = d.ptr<float>(y);
      float* diff = lr_difference.ptr<float>(y);
      const float* r = dr.ptr<float>(y);
      for (int x = 0; x < d.cols; ++x) {
        if (std::isnan(l[x])) continue;
        const int xr = static_cast<int>(std::lround(x - l[x]));
        if (xr >= 0 && xr < d.cols && !std::isnan(r[xr])) diff[x] = std::abs(r[xr] - l[x]);
        if (!(diff[x] <= o.lr_max_diff_px)) l[x] = kNaN;
      }
    }
  }
  if (o.speckle_window > 0) {
    // OpenCV's speckle filter on 1/16 px integers (NaN -> its new value).
    cv::Mat s(d.size(), CV_16S);
    const int16_t invalid = static_cast<int16_t>(16 * o.min_disparity - 16);
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const float v = d.at<float>(y, x);
        s.at<int16_t>(y, x) = std::isnan(v) ? invalid : static_cast<int16_t>(std::lround(16 * v));
      }
    }
    cv::filterSpeckles(s, invalid, o.speckle_window, static_cast<int>(std::lround(16 * o.speckle_range_px)));
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        if (s.at<int16_t>(y, x) == invalid) d.at<float>(y, x) = kNaN;
      }
    }
  }
  cv::Mat sigma(d.size(), CV_32F, cv::Scalar(kNaN)), texture = sigma.clone();
  if (o.subpixel_iterations > 0) {
    RefineSubpixel(left, right, o.subpixel_iterations, o.subpixel_window, &d, &sigma, &texture);
  }
  if (o.fill_gaps_px > 0) {
    for (int y = 0; y < d.rows; ++y) {
      float* row = d.ptr<float>(y);
      int last = -1;  // the last valid pixel
      for (int x = 0; x < d.cols; ++x) {
        if (std::isnan(row[x])) continue;
        if (last >= 0 && x - last > 1 && x - last - 1 <= o.fill_gaps_px) {
          const float fill = std::min(row[last], row[x]);
          for (int g = last + 1; g < x; ++g) row[g] = fill;
        }
        last = x;
      }
    }
  }
  if (confidence) {
    // Measures of dropped disparities are NaN (gap-filled ones have none).
    for (cv::Mat* m : {&sigma, &texture, &lr_difference}) {
      for (int y = 0; y < d.rows; ++y) {
        const float* dp = d.ptr<float>(y);
        float* mp = m->ptr<float>(y);
        for (int x = 0; x < d.cols; ++x) {
          if (std::isnan(dp[x])) mp[x] = kNaN;
        }
      }
    }
    *confidence = {sigma, texture, lr_difference};
  }
  return d;
}

}  // namespace seamap
