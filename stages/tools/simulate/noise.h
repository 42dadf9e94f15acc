// Deterministic lattice value noise for the simulator's terrain and albedo:
// the same (seed, coordinates) always give the same value, on any thread.
#pragma once

#include <cmath>
#include <cstdint>

namespace seamap::sim {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Uniform in [-1, 1] at integer lattice point (ix, iy) of noise channel `channel`.
inline double LatticeValue(uint64_t seed, int64_t ix, int64_t iy, uint64_t channel) {
  // Odd multipliers decorrelate the coordinates; one finaliser mixes the bits.
  const uint64_t h = SplitMix64(seed ^ (static_cast<uint64_t>(ix) * 0x632BE59BD9B4E019ull) ^
                                (static_cast<uint64_t>(iy) * 0x9E6C63D0676A9A99ull) ^
                                (channel * 0xD6E8FEB86659FD93ull));
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

// The lattice values at the corners of cell (ix, iy) of a channel. Each
// thread remembers the last cell asked of each channel: neighbouring samples
// (pixels millimetres apart, against wavelengths of centimetres to metres)
// mostly fall in the same cell, and the values are the same either way.
struct LatticeCell {
  uint64_t seed = 0, channel = ~0ull;
  int64_t ix = 0, iy = 0;
  double v00 = 0, v10 = 0, v01 = 0, v11 = 0;
};
inline const LatticeCell& CellOf(uint64_t seed, int64_t ix, int64_t iy, uint64_t channel) {
  thread_local LatticeCell cache[256];
  LatticeCell& cell = cache[channel & 255];
  if (cell.channel != channel || cell.ix != ix || cell.iy != iy || cell.seed != seed) {
    cell = {seed,
            channel,
            ix,
            iy,
            LatticeValue(seed, ix, iy, channel),
            LatticeValue(seed, ix + 1, iy, channel),
            LatticeValue(seed, ix, iy + 1, channel),
            LatticeValue(seed, ix + 1, iy + 1, channel)};
  }
  return cell;
}

// Smooth (quintic-faded) value noise in [-1, 1] with unit lattice spacing.
inline double ValueNoise(uint64_t seed, double x, double y, uint64_t channel) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const double tx = x - fx, ty = y - fy;
  const double ux = tx * tx * tx * (tx * (tx * 6 - 15) + 10), uy = ty * ty * ty * (ty * (ty * 6 - 15) + 10);
  const LatticeCell& v = CellOf(seed, ix, iy, channel);
  return (1 - uy) * ((1 - ux) * v.v00 + ux * v.v10) + uy * ((1 - ux) * v.v01 + ux * v.v11);
}

// Fractal sum of `octaves` octaves from wavelength `wavelength_m` down, each
// half the previous wavelength with amplitude multiplied by `gain`. Octaves are
// rotated against each other so that no lattice direction shows.
struct OctaveRotations {
  static constexpr int kMax = 16;
  double cos_a[kMax], sin_a[kMax];
  OctaveRotations() {
    for (int o = 0; o < kMax; ++o) {
      cos_a[o] = std::cos(0.5 + 1.1 * o);
      sin_a[o] = std::sin(0.5 + 1.1 * o);
    }
  }
};

inline double Fbm(uint64_t seed, double x, double y, double wavelength_m, int octaves, double gain, uint64_t channel) {
  static const OctaveRotations rot;
  double sum = 0.0, amplitude = 1.0, norm = 0.0, w = wavelength_m;
  for (int o = 0; o < octaves && o < OctaveRotations::kMax; ++o) {
    const double c = rot.cos_a[o], s = rot.sin_a[o];
    sum += amplitude * ValueNoise(seed, (c * x - s * y) / w + 17.3 * o, (s * x + c * y) / w - 5.1 * o, channel + o);
    norm += amplitude;
    amplitude *= gain;
    w *= 0.5;
  }
  return sum / norm;
}

}  // namespace seamap::sim
