// The radial-tangential (OpenCV k1 k2 p1 p2 k3) projection, templated so that
// Ceres cost functions differentiate the same code the camera model runs.
#pragma once

#include <array>

namespace seamap {

// Distorted pixel (u, v) of normalised undistorted coordinates (x, y).
template <typename T>
void DistortAndScale(double fx, double fy, double cx, double cy, const std::array<double, 5>& d, const T& x,
                     const T& y, T* u, T* v) {
  const T r2 = x * x + y * y;
  const T radial = T(1.0) + r2 * (T(d[0]) + r2 * (T(d[1]) + r2 * T(d[4])));
  const T xd = x * radial + T(2.0 * d[2]) * x * y + T(d[3]) * (r2 + T(2.0) * x * x);
  const T yd = y * radial + T(d[2]) * (r2 + T(2.0) * y * y) + T(2.0 * d[3]) * x * y;
  *u = T(fx) * xd + T(cx);
  *v = T(fy) * yd + T(cy);
}

}  // namespace seamap
