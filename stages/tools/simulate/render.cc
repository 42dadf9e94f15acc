#include "render.h"

#include <cmath>
#include <random>

namespace seamap::sim {

bool IntersectTerrain(const Terrain& terrain, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d* hit) {
  if (d.z() <= 1e-6) return false;  // looking up or along the horizon
  // A step of g / (d_z + L |d_xy|) cannot cross the surface when the gap is g
  // and the slope is at most L, so the march never skips the first hit.
  const double rate = d.z() + terrain.MaxSlope() * d.head<2>().norm();
  double s = std::max(0.0, (terrain.MinDepth() - o.z()) / d.z());
  for (int it = 0; it < 2000; ++it) {
    const Eigen::Vector3d p = o + s * d;
    const double depth = terrain.Depth(p.x(), p.y());
    if (std::isnan(depth)) return false;
    const double gap = depth - p.z();
    if (gap < 1e-5) {
      *hit = p;
      return gap > -1e-4;
    }
    s += gap / rate;
  }
  return false;
}

Renderer::Renderer(const Terrain& terrain, const PinholeCamera& camera, const RenderSettings& settings)
    : terrain_(terrain), camera_(camera), settings_(settings) {
  std::vector<Eigen::Vector2d> pixels;
  pixels.reserve(static_cast<size_t>(camera.width) * camera.height);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) pixels.emplace_back(u, v);
  const std::vector<Eigen::Vector2d> normalized = camera.UndistortMany(pixels);
  rays_.reserve(normalized.size());
  for (const auto& n : normalized) rays_.push_back(Eigen::Vector3d(n.x(), n.y(), 1.0).normalized());
}

cv::Mat Renderer::Render(const Rigid3& world_from_camera, const Eigen::Vector3d& light, uint64_t noise_seed) const {
  cv::Mat image(camera_.height, camera_.width, CV_8UC3);
  const Eigen::Matrix3d R = world_from_camera.RotationMatrix();
  const Eigen::Vector3d& centre = world_from_camera.translation;
  std::mt19937_64 rng(noise_seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (int v = 0; v < camera_.height; ++v) {
    cv::Vec3b* row = image.ptr<cv::Vec3b>(v);
    for (int u = 0; u < camera_.width; ++u) {
      const Eigen::Vector3d& ray = rays_[static_cast<size_t>(v) * camera_.width + u];
      Eigen::Vector3d hit;
      Eigen::Vector3d radiance = Eigen::Vector3d::Zero();
      if (IntersectTerrain(terrain_, centre, R * ray, &hit)) {
        Eigen::Vector2d g;
        terrain_.DepthAndGradient(hit.x(), hit.y(), &g);
        const Eigen::Vector3d normal = Eigen::Vector3d(g.x(), g.y(), -1.0).normalized();
        const Eigen::Vector3d to_light = light - hit;
        const double r_light = to_light.norm(), r_camera = (centre - hit).norm();
        const double cosine = std::max(0.0, normal.dot(to_light / r_light));
        const double vignette = std::pow(ray.z(), 4);
        const Eigen::Vector3d albedo = terrain_.Albedo(hit.x(), hit.y());
        for (int c = 0; c < 3; ++c) {
          radiance[c] = settings_.gain * albedo[c] * cosine * vignette *
                        std::exp(-settings_.attenuation_per_m[c] * (r_light + r_camera)) / (r_light * r_light);
        }
      }
      for (int c = 0; c < 3; ++c) {
        const double dn = 255.0 * std::pow(std::clamp(radiance[c], 0.0, 1.0), 1.0 / 2.2);
        const double sigma = std::sqrt(settings_.read_noise_dn * settings_.read_noise_dn + settings_.shot_noise * dn);
        row[u][2 - c] = cv::saturate_cast<uint8_t>(dn + sigma * gauss(rng));  // BGR
      }
    }
  }
  return image;
}

}  // namespace seamap::sim
