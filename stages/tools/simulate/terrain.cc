#include "terrain.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "noise.h"

namespace seamap::sim {
namespace {

struct Rock {
  double north, east, radius, height, cos_a, sin_a, ratio;
};

double SmoothStep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

Terrain::Terrain(const TerrainSpec& spec) : spec_(spec) {
  const int rows = static_cast<int>(std::ceil((spec.north_max_m - spec.north_min_m) / spec.cell_m)) + 1;
  const int cols = static_cast<int>(std::ceil((spec.east_max_m - spec.east_min_m) / spec.cell_m)) + 1;
  depth_.create(rows, cols, CV_64F);
  rock_ = cv::Mat::zeros(rows, cols, CV_32F);
  const uint64_t seed = SplitMix64(spec.seed ^ 0x7e44a1ull);

  // Multi-scale relief (height above the base depth, metres, up positive).
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      const double n = spec.north_min_m + r * spec.cell_m;
      double* row = depth_.ptr<double>(r);
      for (int c = 0; c < cols; ++c) {
        const double e = spec.east_min_m + c * spec.cell_m;
        const double large = 0.95 * Fbm(seed, n, e, 14.0, 3, 0.45, 1);
        const double ridge_noise = Fbm(seed, n, e, 6.0, 2, 0.5, 10);
        const double ridges = 0.45 * std::pow(1.0 - std::abs(ridge_noise), 3.0);
        const double medium = 0.10 * Fbm(seed, n, e, 1.2, 3, 0.5, 20);
        const double theta = 0.6 + 0.8 * Fbm(seed, n, e, 8.0, 2, 0.5, 30);
        const double ripple_phase = (n * std::cos(theta) + e * std::sin(theta)) / 0.22 * 2.0 * M_PI;
        const double ripple_amp = 0.018 * (0.5 + 0.5 * Fbm(seed, n, e, 3.0, 2, 0.5, 40));
        const double ripples = ripple_amp * std::sin(ripple_phase + 4.0 * Fbm(seed, n, e, 1.5, 2, 0.5, 50));
        const double fine = 0.003 * Fbm(seed, n, e, 0.06, 3, 0.5, 60);
        row[c] = large + ridges + medium + ripples + fine;
      }
    }
  });

  // Rocks: smooth elliptical domes on top of the sediment.
  std::mt19937_64 rng(seed ^ 0x50c45ull);
  const double area = (spec.north_max_m - spec.north_min_m) * (spec.east_max_m - spec.east_min_m);
  const int num_rocks = static_cast<int>(0.22 * area);
  std::uniform_real_distribution<double> un(spec.north_min_m, spec.north_max_m), ue(spec.east_min_m, spec.east_max_m),
      u01(0.0, 1.0);
  for (int k = 0; k < num_rocks; ++k) {
    const double angle = u01(rng) * M_PI;
    Rock rock{un(rng), ue(rng), 0.1 + 0.38 * std::pow(u01(rng), 1.5), 0.0, std::cos(angle), std::sin(angle),
              0.55 + 0.45 * u01(rng)};
    rock.height = rock.radius * (0.35 + 0.5 * u01(rng));
    const int r0 = std::max(0, static_cast<int>((rock.north - rock.radius - spec.north_min_m) / spec.cell_m));
    const int r1 = std::min(rows - 1, static_cast<int>((rock.north + rock.radius - spec.north_min_m) / spec.cell_m) + 1);
    const int c0 = std::max(0, static_cast<int>((rock.east - rock.radius - spec.east_min_m) / spec.cell_m));
    const int c1 = std::min(cols - 1, static_cast<int>((rock.east + rock.radius - spec.east_min_m) / spec.cell_m) + 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const double dn = spec.north_min_m + r * spec.cell_m - rock.north;
        const double de = spec.east_min_m + c * spec.cell_m - rock.east;
        const double u = (rock.cos_a * dn + rock.sin_a * de) / rock.radius;
        const double v = (-rock.sin_a * dn + rock.cos_a * de) / (rock.radius * rock.ratio);
        // Irregular outline: the radius varies with the direction.
        const double angle_k = std::atan2(v, u);
        const double wobble = 1.0 + 0.18 * ValueNoise(seed + k, 1.5 * std::cos(angle_k), 1.5 * std::sin(angle_k), 70);
        const double q2 = (u * u + v * v) / (wobble * wobble);
        if (q2 >= 1.0) continue;
        const double dome = rock.height * (1.0 - q2) * (1.0 - q2);
        depth_.at<double>(r, c) += dome;
        rock_.at<float>(r, c) = std::max(rock_.at<float>(r, c), static_cast<float>(SmoothStep(0.85, 0.6, std::sqrt(q2))));
      }
    }
  }

  // Height above base -> depth (positive down).
  depth_ = spec.base_depth_m - depth_;
  cv::minMaxLoc(depth_, &min_depth_, &max_depth_);
  double max_dn = 0, max_de = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      if (r + 1 < rows) max_dn = std::max(max_dn, std::abs(depth_.at<double>(r + 1, c) - depth_.at<double>(r, c)));
      if (c + 1 < cols) max_de = std::max(max_de, std::abs(depth_.at<double>(r, c + 1) - depth_.at<double>(r, c)));
    }
  }
  max_slope_ = 1.01 * std::hypot(max_dn, max_de) / spec.cell_m;

  cv::Mat coarse;
  const double scale = spec.cell_m / smooth_cell_m_;
  cv::resize(depth_, coarse, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::GaussianBlur(coarse, smooth_, cv::Size(0, 0), 1.5 / smooth_cell_m_, 0, cv::BORDER_REPLICATE);
}

bool Terrain::Contains(double n, double e) const {
  return n >= spec_.north_min_m && e >= spec_.east_min_m && n <= spec_.north_min_m + (depth_.rows - 1) * spec_.cell_m &&
         e <= spec_.east_min_m + (depth_.cols - 1) * spec_.cell_m;
}

double Terrain::DepthAndGradient(double n, double e, Eigen::Vector2d* gradient) const {
  if (!Contains(n, e)) return std::nan("");
  const double fr = (n - spec_.north_min_m) / spec_.cell_m, fc = (e - spec_.east_min_m) / spec_.cell_m;
  const int r = std::min(static_cast<int>(fr), depth_.rows - 2), c = std::min(static_cast<int>(fc), depth_.cols - 2);
  const double tr = fr - r, tc = fc - c;
  const double* row0 = depth_.ptr<double>(r);
  const double* row1 = depth_.ptr<double>(r + 1);
  const double v00 = row0[c], v01 = row0[c + 1], v10 = row1[c], v11 = row1[c + 1];
  if (gradient) {
    (*gradient)[0] = ((1 - tc) * (v10 - v00) + tc * (v11 - v01)) / spec_.cell_m;
    (*gradient)[1] = ((1 - tr) * (v01 - v00) + tr * (v11 - v10)) / spec_.cell_m;
  }
  return (1 - tr) * ((1 - tc) * v00 + tc * v01) + tr * ((1 - tc) * v10 + tc * v11);
}

double Terrain::Depth(double n, double e) const { return DepthAndGradient(n, e, nullptr); }

double Terrain::SmoothDepth(double n, double e) const {
  const double fr = std::clamp((n - spec_.north_min_m) / smooth_cell_m_, 0.0, smooth_.rows - 1.001);
  const double fc = std::clamp((e - spec_.east_min_m) / smooth_cell_m_, 0.0, smooth_.cols - 1.001);
  const int r = static_cast<int>(fr), c = static_cast<int>(fc);
  const double tr = fr - r, tc = fc - c;
  return (1 - tr) * ((1 - tc) * smooth_.at<double>(r, c) + tc * smooth_.at<double>(r, c + 1)) +
         tr * ((1 - tc) * smooth_.at<double>(r + 1, c) + tc * smooth_.at<double>(r + 1, c + 1));
}

Eigen::Vector3d Terrain::Albedo(double n, double e) const {
  const uint64_t seed = SplitMix64(spec_.seed ^ 0xa1bed0ull);
  // Sediment: sand and silt, patches of algae, shell fragments and pebbles.
  const double silt = SmoothStep(-0.25, 0.35, Fbm(seed, n, e, 4.0, 3, 0.5, 100));
  Eigen::Vector3d colour = (1 - silt) * Eigen::Vector3d(0.80, 0.72, 0.55) + silt * Eigen::Vector3d(0.50, 0.46, 0.38);
  const double algae = SmoothStep(0.25, 0.45, Fbm(seed, n, e, 2.5, 4, 0.55, 110));
  colour = (1 - 0.7 * algae) * colour + 0.7 * algae * Eigen::Vector3d(0.25, 0.42, 0.18);
  // Luminance texture at every scale from metres down to the pixel footprint
  // (~3 mm at 2 m): what stereo matching and feature tracking lock onto.
  double lum = 0.62 + 0.30 * Fbm(seed, n, e, 1.5, 5, 0.6, 120) + 0.22 * Fbm(seed, n, e, 0.09, 5, 0.8, 125);
  const double pebbles = SmoothStep(0.35, 0.6, Fbm(seed, n, e, 0.06, 2, 0.4, 130));
  lum *= 1.0 - 0.5 * pebbles;
  const double shells = SmoothStep(0.45, 0.65, Fbm(seed, n, e, 0.045, 2, 0.4, 140));
  lum = lum * (1 - 0.8 * shells) + 1.1 * 0.8 * shells;
  // Rock: grey, its own texture.
  const double fr = std::clamp((n - spec_.north_min_m) / spec_.cell_m, 0.0, rock_.rows - 1.0);
  const double fc = std::clamp((e - spec_.east_min_m) / spec_.cell_m, 0.0, rock_.cols - 1.0);
  const double rock = rock_.at<float>(static_cast<int>(std::lround(fr)), static_cast<int>(std::lround(fc)));
  if (rock > 0) {
    const double rock_lum = 0.5 + 0.45 * Fbm(seed, n, e, 0.4, 7, 0.7, 150);
    const Eigen::Vector3d rock_colour(0.42, 0.40, 0.39);
    colour = (1 - rock) * colour + rock * rock_colour;
    lum = (1 - rock) * lum + rock * rock_lum * 1.3;
  }
  return (colour * std::clamp(lum, 0.02, 1.4)).cwiseMin(1.0);
}

}  // namespace seamap::sim
