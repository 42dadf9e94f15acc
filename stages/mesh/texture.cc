#include "texture.h"

#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <unordered_map>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "seamap/core/error.h"
#include "seamap/core/image.h"
#include "seamap/core/parallel.h"
#include "seamap/core/progress.h"

namespace seamap::mesh {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

struct Candidate {
  int face, view;
  float score;
};

// Faces binned by their centroid's north-east position.
class FaceGrid {
 public:
  FaceGrid(const std::vector<Eigen::Vector3d>& centroids, double cell) : cell_(cell) {
    for (size_t f = 0; f < centroids.size(); ++f) {
      bins_[Key(Index(centroids[f].x()), Index(centroids[f].y()))].push_back(static_cast<int>(f));
    }
  }
  void Query(const Eigen::Vector3d& centre, double radius, std::vector<int>* out) const {
    out->clear();
    for (long i = Index(centre.x() - radius); i <= Index(centre.x() + radius); ++i) {
      for (long j = Index(centre.y() - radius); j <= Index(centre.y() + radius); ++j) {
        const auto it = bins_.find(Key(i, j));
        if (it != bins_.end()) out->insert(out->end(), it->second.begin(), it->second.end());
      }
    }
  }

 private:
  long Index(double v) const { return static_cast<long>(std::floor(v / cell_)); }
  static uint64_t Key(long i, long j) { return (static_cast<uint64_t>(i) << 32) ^ static_cast<uint32_t>(j); }
  double cell_;
  std::unordered_map<uint64_t, std::vector<int>> bins_;
};

cv::Mat ReadImage(const std::string& path, int flags) {
  cv::Mat image = cv::imread(path, flags);
  if (image.empty()) throw IoError(path, "cannot read the image (needed for the mesh texture)");
  return image;
}

// The mean of a 3 x 3 window about an image point (pixel centres at integers).
cv::Vec3f WindowMean(const cv::Mat& image, const Eigen::Vector2f& p) {
  cv::Vec3f sum(0, 0, 0);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) sum += BilinearBgr(image, p.x() + dx, p.y() + dy);
  return sum / 9.f;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct Chart {
  int view = -1;
  std::vector<int> faces;
  cv::Rect roi;   // in the image
  cv::Rect rect;  // in the atlas
  double sx = 1, sy = 1;
};

// Shelf packing, tallest first, into `width`; returns the height used (or -1
// when a chart is wider than the atlas). rect.size() must be set.
int Pack(std::vector<Chart>* charts, int width, int reserved) {
  std::vector<int> order(charts->size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return (*charts)[a].rect.height > (*charts)[b].rect.height; });
  int x = reserved, y = 0, shelf = reserved;
  for (const int i : order) {
    cv::Rect& r = (*charts)[i].rect;
    if (r.width > width) return -1;
    if (x + r.width > width) {
      y += shelf;
      x = 0;
      shelf = 0;
    }
    r.x = x;
    r.y = y;
    x += r.width;
    shelf = std::max(shelf, r.height);
  }
  return y + shelf;
}

}  // namespace

TextureResult TextureFaces(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                           const PinholeCamera& cam, const std::vector<CameraView>& views, const TextureSettings& s,
                           const std::vector<cv::Vec3f>* anchors) {
  auto anchor_of = [&](int v) -> const cv::Vec3f* {
    return anchors && !anchors->empty() && (*anchors)[v][0] >= 0 ? &(*anchors)[v] : nullptr;
  };
  const int num_faces = static_cast<int>(faces.size());
  TextureResult result;
  result.uv.resize(faces.size());
  result.face_view.assign(faces.size(), -1);

  // Faces: centroid and front normal.
  std::vector<Eigen::Vector3d> centroid(faces.size()), normal(faces.size());
  double max_depth = -1e30;
  for (const Eigen::Vector3d& v : vertices) max_depth = std::max(max_depth, v.z());
  double mean_edge = 0;
  for (int f = 0; f < num_faces; ++f) {
    const Eigen::Vector3d &a = vertices[faces[f][0]], &b = vertices[faces[f][1]], &c = vertices[faces[f][2]];
    centroid[f] = (a + b + c) / 3.0;
    normal[f] = (b - a).cross(c - a).normalized();
    mean_edge += (b - a).norm() / std::max(1, num_faces);
  }
  const double half_diagonal = 0.5 * std::hypot(cam.width, cam.height) / cam.fx;
  double reach = 0;
  for (const CameraView& v : views) reach = std::max(reach, 1.5 * (max_depth - v.centre.z()) * half_diagonal);
  const FaceGrid grid(centroid, std::max(reach / 2, 4 * mean_edge + 1e-6));

  // 1. Every view's visible faces with their scores: projected area, the
  // off-axis angle (lenses and lights fall off), distance to the image border
  // and the image's sharpness. A face is visible when three of four points on
  // it are not behind the depth buffer of everything the view sees.
  const int d = s.visibility_downsample;
  const int zw = (cam.width + d - 1) / d, zh = (cam.height + d - 1) / d;
  const double feather_px = 0.1 * std::min(cam.width, cam.height);
  std::vector<std::vector<Candidate>> per_view(views.size());
  std::optional<Progress> progress;
  if (s.show_progress) progress.emplace("texture views", static_cast<int64_t>(views.size()));
  std::mutex progress_mutex;
  ParallelFor(static_cast<int>(views.size()), s.threads, [&](int k, int) {
    const CameraView& view = views[k];
    {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      if (progress) progress->Tick();
    }
    std::vector<int> near;
    grid.Query(view.centre, reach, &near);
    if (near.empty()) return;
    cv::Mat zbuf(zh, zw, CV_32F, cv::Scalar(kInf));
    std::vector<std::array<Eigen::Vector2d, 3>> px(near.size());
    std::vector<char> usable(near.size(), 0);
    for (size_t i = 0; i < near.size(); ++i) {
      const std::array<int, 3>& f = faces[near[i]];
      std::array<double, 3> inv_z{};
      bool front = true;
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d pc = view.camera_from_world * vertices[f[j]];
        if (pc.z() < 1e-3) front = false;
        inv_z[j] = 1 / std::max(pc.z(), 1e-3);
        px[i][j] = cam.Project(pc);
      }
      if (!front) continue;
      usable[i] = 1;
      const Eigen::Vector2d a = (px[i][0] + Eigen::Vector2d(0.5, 0.5)) / d, b = (px[i][1] + Eigen::Vector2d(0.5, 0.5)) / d,
                            c = (px[i][2] + Eigen::Vector2d(0.5, 0.5)) / d;
      RasterTriangle(a, b, c, zw, zh, [&](int x, int y, double w0, double w1, double w2) {
        const float z = static_cast<float>(1 / (w0 * inv_z[0] + w1 * inv_z[1] + w2 * inv_z[2]));
        float& cell = zbuf.at<float>(y, x);
        cell = std::min(cell, z);
      });
    }
    cv::Mat grey = ReadImage(view.image, cv::IMREAD_GRAYSCALE), lap;
    cv::Laplacian(grey, lap, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(lap, mean, sd);
    const double sharpness = std::sqrt(std::max(1e-3, sd[0] * sd[0]));
    std::vector<Candidate>& out = per_view[k];
    for (size_t i = 0; i < near.size(); ++i) {
      if (!usable[i]) continue;
      const int f = near[i];
      if (normal[f].dot(view.centre - centroid[f]) <= 0) continue;  // seen from behind
      double border = 1e30;
      for (const Eigen::Vector2d& p : px[i]) {
        border = std::min({border, p.x() + 0.5, p.y() + 0.5, cam.width - 0.5 - p.x(), cam.height - 0.5 - p.y()});
      }
      if (border < 2) continue;
      int seen = 0;
      for (int q = 0; q < 4; ++q) {
        Eigen::Vector3d p = centroid[f];
        if (q < 3) p = 0.6 * vertices[faces[f][q]] + 0.2 * (vertices[faces[f][(q + 1) % 3]] + vertices[faces[f][(q + 2) % 3]]);
        const Eigen::Vector3d pc = view.camera_from_world * p;
        const Eigen::Vector2d pp = (cam.Project(pc) + Eigen::Vector2d(0.5, 0.5)) / d;
        const int x = std::clamp(static_cast<int>(pp.x()), 0, zw - 1), y = std::clamp(static_cast<int>(pp.y()), 0, zh - 1);
        const double tolerance = s.depth_tolerance_m + 1.5 * d * pc.z() / cam.fx;
        if (pc.z() <= zbuf.at<float>(y, x) + tolerance) ++seen;
      }
      if (seen < 3) continue;
      const Eigen::Vector2d e1 = px[i][1] - px[i][0], e2 = px[i][2] - px[i][0];
      const double area = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
      const double cos_axis = (view.camera_from_world * centroid[f]).normalized().z();
      const double score = area * std::pow(cos_axis, 4) * std::min(1.0, border / feather_px) * sharpness;
      if (score > 0) out.push_back({f, k, static_cast<float>(score)});
    }
  });
  if (progress) progress->Finish();

  // Candidates per face (compressed rows), best first.
  std::vector<int> start(faces.size() + 1, 0);
  for (const auto& v : per_view)
    for (const Candidate& c : v) ++start[c.face + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<Candidate> cand(static_cast<size_t>(start.back()));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (const auto& v : per_view)
      for (const Candidate& c : v) cand[fill[c.face]++] = c;
    per_view.clear();
    per_view.shrink_to_fit();
  }
  for (int f = 0; f < num_faces; ++f) {
    std::stable_sort(cand.begin() + start[f], cand.begin() + start[f + 1],
                     [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  }

  // Face adjacency across edges.
  std::vector<std::array<int, 3>> neighbour(faces.size(), {-1, -1, -1});
  {
    std::unordered_map<uint64_t, std::pair<int, int>> edges;
    edges.reserve(faces.size() * 2);
    for (int f = 0; f < num_faces; ++f) {
      for (int j = 0; j < 3; ++j) {
        const uint32_t a = faces[f][j], b = faces[f][(j + 1) % 3];
        const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
        const auto [it, inserted] = edges.emplace(key, std::make_pair(f, j));
        if (!inserted) {
          neighbour[f][j] = it->second.first;
          neighbour[it->second.first][it->second.second] = f;
        }
      }
    }
  }

  // 2. Labels: the best view, then a few sweeps that trade score for fewer
  // chart boundaries (iterated conditional modes on a Potts model).
  std::vector<int>& label = result.face_view;
  for (int f = 0; f < num_faces; ++f) {
    if (start[f + 1] > start[f]) label[f] = cand[start[f]].view;
  }
  for (int sweep = 0; sweep < 5 && s.smoothness > 0; ++sweep) {
    int changed = 0;
    for (int f = 0; f < num_faces; ++f) {
      if (start[f + 1] == start[f]) continue;
      const double best = cand[start[f]].score;
      double best_cost = 1e300;
      int best_view = label[f];
      for (int i = start[f]; i < start[f + 1]; ++i) {
        double cost = -std::log(cand[i].score / best);
        for (const int g : neighbour[f]) {
          if (g >= 0 && label[g] != cand[i].view) cost += s.smoothness;
        }
        if (cost < best_cost - 1e-12) best_cost = cost, best_view = cand[i].view;
      }
      if (best_view != label[f]) label[f] = best_view, ++changed;
    }
    if (changed == 0) break;
  }

  // 3. Charts: connected faces of one view.
  std::vector<int> chart_of(faces.size(), -1);
  std::vector<Chart> charts;
  for (int f = 0; f < num_faces; ++f) {
    if (label[f] < 0 || chart_of[f] >= 0) continue;
    Chart chart;
    chart.view = label[f];
    std::vector<int> stack = {f};
    chart_of[f] = static_cast<int>(charts.size());
    while (!stack.empty()) {
      const int g = stack.back();
      stack.pop_back();
      chart.faces.push_back(g);
      for (const int h : neighbour[g]) {
        if (h >= 0 && chart_of[h] < 0 && label[h] == chart.view) {
          chart_of[h] = static_cast<int>(charts.size());
          stack.push_back(h);
        }
      }
    }
    charts.push_back(std::move(chart));
  }
  result.charts = static_cast<int>(charts.size());
  // Each corner's image point in its face's view.
  std::vector<std::array<Eigen::Vector2f, 3>> corner_px(faces.size());
  for (Chart& chart : charts) {
    const CameraView& view = views[chart.view];
    double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
    for (const int f : chart.faces) {
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector2d p = cam.Project(view.camera_from_world * vertices[faces[f][j]]);
        corner_px[f][j] = p.cast<float>();
        x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
      }
    }
    constexpr int kPad = 2;
    chart.roi = cv::Rect(cv::Point(static_cast<int>(std::floor(x0)) - kPad, static_cast<int>(std::floor(y0)) - kPad),
                         cv::Point(static_cast<int>(std::ceil(x1)) + kPad + 1, static_cast<int>(std::ceil(y1)) + kPad + 1)) &
                cv::Rect(0, 0, cam.width, cam.height);
  }

  // 4. The atlas: charts packed at the finest scale that fits; the corner
  // (4 x 4 texels) is the grey of faces no view sees.
  constexpr int kReserved = 4;
  double scale = s.texel_scale;
  int width = 0, height = -1;
  for (int attempt = 0; attempt < 60; ++attempt, scale *= 0.92) {
    double total = kReserved * kReserved;
    int widest = kReserved;
    for (Chart& chart : charts) {
      chart.rect.width = std::max(1, static_cast<int>(std::ceil(chart.roi.width * scale)));
      chart.rect.height = std::max(1, static_cast<int>(std::ceil(chart.roi.height * scale)));
      total += chart.rect.area();
      widest = std::max(widest, chart.rect.width);
    }
    width = 64;
    while (width * width < total / 0.8 || width < widest) width *= 2;
    if (width > s.atlas_max_px) {
      if (widest > s.atlas_max_px) continue;
      width = s.atlas_max_px;
    }
    height = Pack(&charts, width, kReserved);
    if (height > 0 && height <= s.atlas_max_px) break;
    height = -1;
  }
  if (height < 0) throw Error("mesh texture: the charts do not fit an atlas of " + std::to_string(s.atlas_max_px) + " px");
  height = std::max(height, kReserved);
  height = (height + 3) / 4 * 4;
  result.texel_scale = scale;
  cv::Mat atlas(height, width, CV_8UC3, cv::Scalar(128, 128, 128));
  for (Chart& chart : charts) {
    chart.sx = static_cast<double>(chart.rect.width) / chart.roi.width;
    chart.sy = static_cast<double>(chart.rect.height) / chart.roi.height;
  }
  auto atlas_point = [&](const Chart& chart, const Eigen::Vector2f& p) {  // texel coordinates, edges at integers
    return Eigen::Vector2d(chart.rect.x + (p.x() - chart.roi.x + 0.5) * chart.sx,
                           chart.rect.y + (p.y() - chart.roi.y + 0.5) * chart.sy);
  };
  const Eigen::Vector2f grey_uv(2.f / width, 1.f - 2.f / height);
  for (int f = 0; f < num_faces; ++f) {
    if (label[f] < 0) {
      result.uv[f] = {grey_uv, grey_uv, grey_uv};
      continue;
    }
    ++result.textured_faces;
    const Chart& chart = charts[chart_of[f]];
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector2d t = atlas_point(chart, corner_px[f][j]);
      result.uv[f][j] = Eigen::Vector2f(static_cast<float>(t.x() / width), static_cast<float>(1 - t.y() / height));
    }
  }

  // 5. Cut the charts from their images (view by view, each image read once)
  // and sample each chart's colour at its vertices.
  struct VertexSample {
    int vertex, chart;
    cv::Vec3f colour;       // the image's, about the vertex
    cv::Vec3f attenuation;  // the colour correction's factor there
    cv::Vec3f Corrected() const { return colour.mul(attenuation); }
  };
  std::vector<VertexSample> samples;
  for (int c = 0; c < static_cast<int>(charts.size()); ++c) {
    for (const int f : charts[c].faces)
      for (int j = 0; j < 3; ++j) samples.push_back({faces[f][j], c, {}, {1, 1, 1}});
  }
  std::sort(samples.begin(), samples.end(), [](const VertexSample& a, const VertexSample& b) {
    return a.chart != b.chart ? a.chart < b.chart : a.vertex < b.vertex;
  });
  samples.erase(std::unique(samples.begin(), samples.end(),
                            [](const VertexSample& a, const VertexSample& b) {
                              return a.chart == b.chart && a.vertex == b.vertex;
                            }),
                samples.end());
  std::vector<int> sample_start(charts.size() + 1, 0);
  for (const VertexSample& v : samples) ++sample_start[v.chart + 1];
  std::partial_sum(sample_start.begin(), sample_start.end(), sample_start.begin());
  std::vector<std::vector<int>> charts_of_view(views.size());
  for (int c = 0; c < static_cast<int>(charts.size()); ++c) charts_of_view[charts[c].view].push_back(c);
  std::vector<int> used_views;
  for (int k = 0; k < static_cast<int>(views.size()); ++k)
    if (!charts_of_view[k].empty()) used_views.push_back(k);
  ParallelFor(static_cast<int>(used_views.size()), s.threads, [&](int i, int) {
    const int k = used_views[i];
    const cv::Mat image = ReadImage(views[k].image, cv::IMREAD_COLOR);
    for (const int c : charts_of_view[k]) {
      const Chart& chart = charts[c];
      cv::Mat dst = atlas(chart.rect);
      if (chart.rect.size() == chart.roi.size()) {
        image(chart.roi).copyTo(dst);
      } else {
        cv::resize(image(chart.roi), dst, chart.rect.size(), 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
      }
      for (int q = sample_start[c]; q < sample_start[c + 1]; ++q) {
        VertexSample& v = samples[q];
        const Eigen::Vector3d pc = views[k].camera_from_world * vertices[v.vertex];
        v.colour = WindowMean(image, cam.Project(pc).cast<float>());
        for (int ch = 0; ch < 3; ++ch) {
          v.attenuation[ch] =
              static_cast<float>(std::exp(s.attenuation_bgr_per_m[ch] * (pc.norm() - s.attenuation_median_range_m)));
        }
      }
    }
  });

  // Seam edges (faces of two charts), for the seam metric.
  std::vector<std::pair<int, int>> seam_edges;  // (face, corner j: the edge j -> j + 1)
  for (int f = 0; f < num_faces; ++f) {
    for (int j = 0; j < 3; ++j) {
      const int g = neighbour[f][j];
      if (g > f && label[f] >= 0 && label[g] >= 0 && chart_of[f] != chart_of[g]) seam_edges.push_back({f, j});
    }
  }
  auto seam_step = [&]() {
    std::vector<double> steps;
    for (const auto& [f, j] : seam_edges) {
      const int g = neighbour[f][j];
      const int a = faces[f][j], b = faces[f][(j + 1) % 3];
      auto uv_in = [&](int face, int vertex) {
        for (int q = 0; q < 3; ++q)
          if (faces[face][q] == vertex) return result.uv[face][q];
        return result.uv[face][0];
      };
      const Eigen::Vector2f uf = 0.5f * (uv_in(f, a) + uv_in(f, b)), ug = 0.5f * (uv_in(g, a) + uv_in(g, b));
      const cv::Vec3f cf = BilinearBgr(atlas, uf.x() * width - 0.5, (1 - uf.y()) * height - 0.5);
      const cv::Vec3f cg = BilinearBgr(atlas, ug.x() * width - 0.5, (1 - ug.y()) * height - 0.5);
      steps.push_back((std::abs(cf[0] - cg[0]) + std::abs(cf[1] - cg[1]) + std::abs(cf[2] - cg[2])) / 3);
    }
    return Median(steps);
  };
  result.seam_step_raw = seam_step();

  // 6. Levelling: a gain per chart and channel so that the charts meeting at
  // a vertex agree there (least squares, a weak pull towards 1), then at
  // each seam vertex the remaining difference to the charts' mean, blended
  // over the faces to zero at the chart's other vertices.
  const int num_charts = static_cast<int>(charts.size());
  std::vector<cv::Vec3d> gain(charts.size(), cv::Vec3d(1, 1, 1));
  std::vector<int> by_vertex(samples.size());
  std::iota(by_vertex.begin(), by_vertex.end(), 0);
  std::stable_sort(by_vertex.begin(), by_vertex.end(),
                   [&](int a, int b) { return samples[a].vertex < samples[b].vertex; });
  constexpr double kMaxLogStep = 0.4;
  bool anchored = false;
  if (anchors) {
    for (const VertexSample& v : samples) anchored = anchored || anchor_of(v.vertex);
  }
  if (s.level_seams && (num_charts > 1 || anchored)) {
    // In logarithms, so that the fit does not shrink every gain: per seam
    // vertex (log g_a + log y_a - log g_b - log y_b)^2, per anchored vertex
    // (log g_a + log y_a - log anchor)^2, and (log g_a)^2 per chart;
    // reweighted (Cauchy, 5 %) so that a texture edge the two views sample a
    // little apart does not count as light.
    constexpr double kScale = 0.05, kAnchorWeight = 4;
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<std::array<double, 3>> pairs;  // chart a, chart b, log y_a - log y_b
      for (size_t i = 0; i + 1 < by_vertex.size(); ++i) {
        const VertexSample &a = samples[by_vertex[i]], &b = samples[by_vertex[i + 1]];
        if (a.vertex != b.vertex) continue;
        const double d = std::log(std::max(1.f, a.Corrected()[ch])) - std::log(std::max(1.f, b.Corrected()[ch]));
        // (Colours 50 % apart are different surface, not different light.)
        if (std::abs(d) <= kMaxLogStep) pairs.push_back({double(a.chart), double(b.chart), d});
      }
      std::vector<std::array<double, 2>> fixed;  // chart, log y - log anchor
      for (const VertexSample& v : samples) {
        const cv::Vec3f* anchor = anchor_of(v.vertex);
        if (!anchor) continue;
        const double d = std::log(std::max(1.f, v.Corrected()[ch])) - std::log(std::max(1.f, (*anchor)[ch]));
        if (std::abs(d) <= kMaxLogStep) fixed.push_back({double(v.chart), d});
      }
      Eigen::VectorXd log_gain = Eigen::VectorXd::Zero(num_charts);
      for (int iteration = 0; iteration < 4; ++iteration) {
        std::vector<Eigen::Triplet<double>> t;
        Eigen::VectorXd rhs = Eigen::VectorXd::Zero(num_charts);
        for (int c = 0; c < num_charts; ++c) t.emplace_back(c, c, 1.0);
        for (const auto& [fa, fb, d] : pairs) {
          const int a = static_cast<int>(fa), b = static_cast<int>(fb);
          const double r = (log_gain[a] - log_gain[b] + d) / kScale;
          const double w = iteration == 0 ? 1.0 : 1 / (1 + r * r);
          t.emplace_back(a, a, w);
          t.emplace_back(b, b, w);
          t.emplace_back(a, b, -w);
          t.emplace_back(b, a, -w);
          rhs[a] -= w * d;
          rhs[b] += w * d;
        }
        for (const auto& [fa, d] : fixed) {
          // (Weighted up: the anchor is what the neighbouring tile shows
          // already, so the chart must come to it.)
          const int a = static_cast<int>(fa);
          const double r = (log_gain[a] + d) / kScale;
          const double w = kAnchorWeight * (iteration == 0 ? 1.0 : 1 / (1 + r * r));
          t.emplace_back(a, a, w);
          rhs[a] -= w * d;
        }
        Eigen::SparseMatrix<double> normal_matrix(num_charts, num_charts);
        normal_matrix.setFromTriplets(t.begin(), t.end());
        Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal_matrix);
        if (solver.info() != Eigen::Success) break;
        log_gain = solver.solve(rhs);
      }
      for (int c = 0; c < num_charts; ++c) gain[c][ch] = std::clamp(std::exp(log_gain[c]), 0.5, 2.0);
    }
  }
  {
    double lo = 1e9, hi = -1e9;
    for (const cv::Vec3d& g : gain) lo = std::min({lo, g[0], g[1], g[2]}), hi = std::max({hi, g[0], g[1], g[2]});
    spdlog::debug("texture: chart gains in [{:.3f}, {:.3f}]", lo, hi);
  }
  // Per (chart, vertex): the offset that levels the seams.
  std::vector<cv::Vec3f> offset(samples.size(), cv::Vec3f(0, 0, 0));
  if (s.level_seams) {
    for (size_t i = 0; i < by_vertex.size();) {
      size_t j = i;
      cv::Vec3d mean(0, 0, 0);
      while (j < by_vertex.size() && samples[by_vertex[j]].vertex == samples[by_vertex[i]].vertex) {
        const VertexSample& v = samples[by_vertex[j]];
        for (int ch = 0; ch < 3; ++ch) mean[ch] += gain[v.chart][ch] * v.Corrected()[ch];
        ++j;
      }
      mean /= static_cast<double>(std::max<size_t>(1, j - i));
      const cv::Vec3f* anchor = anchor_of(samples[by_vertex[i]].vertex);
      if (anchor) mean = cv::Vec3d((*anchor)[0], (*anchor)[1], (*anchor)[2]);
      bool agree = true;
      for (size_t q = i; q < j; ++q) {
        const VertexSample& v = samples[by_vertex[q]];
        for (int ch = 0; ch < 3; ++ch) {
          const double y = gain[v.chart][ch] * v.Corrected()[ch];
          // (Charts of one tile must agree closely, or they show different
          // surface; a neighbouring tile's colour is met up to the
          // largest step the gains accept.)
          agree = agree && std::abs(std::log(std::max(1.0, y)) - std::log(std::max(1.0, mean[ch]))) <=
                               (anchor ? kMaxLogStep : kMaxLogStep / 4);
        }
      }
      if ((j - i >= 2 || anchor) && agree) {
        for (size_t q = i; q < j; ++q) {
          const VertexSample& v = samples[by_vertex[q]];
          for (int ch = 0; ch < 3; ++ch) {
            offset[by_vertex[q]][ch] =
                static_cast<float>(mean[ch] - gain[v.chart][ch] * v.Corrected()[ch]);
          }
        }
      }
      i = j;
    }
  }
  // The whole patch (its gutter too) takes the colour correction at the
  // chart's median range.
  std::vector<cv::Vec3f> patch_atten(charts.size(), cv::Vec3f(1, 1, 1));
  for (int c = 0; c < num_charts; ++c) {
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<double> a;
      for (int q = sample_start[c]; q < sample_start[c + 1]; ++q) a.push_back(samples[q].attenuation[ch]);
      patch_atten[c][ch] = static_cast<float>(Median(a));
    }
  }
  // Apply: the whole patch (its gutter too) by the chart's gain, then every
  // face's texels by the interpolated per-vertex correction.
  ParallelFor(num_charts, s.threads, [&](int c, int) {
    const Chart& chart = charts[c];
    cv::Mat dst = atlas(chart.rect);
    cv::Mat raw = dst.clone();
    const cv::Vec3f g(static_cast<float>(gain[c][0] * patch_atten[c][0]), static_cast<float>(gain[c][1] * patch_atten[c][1]),
                      static_cast<float>(gain[c][2] * patch_atten[c][2]));
    for (int y = 0; y < dst.rows; ++y) {
      for (int x = 0; x < dst.cols; ++x) {
        cv::Vec3b& p = dst.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) p[ch] = cv::saturate_cast<uint8_t>(p[ch] * g[ch]);
      }
    }
    auto sample_of = [&](int vertex) {
      const auto first = samples.begin() + sample_start[c], last = samples.begin() + sample_start[c + 1];
      const auto it = std::lower_bound(first, last, vertex, [](const VertexSample& a, int v) { return a.vertex < v; });
      return static_cast<int>(it - samples.begin());
    };
    // The faces' texels, then (grown by 1.5 texels) the gutter's next to
    // them, which a viewer's bilinear filter reads at the chart's edge.
    struct Corners {
      std::array<cv::Vec3f, 3> m, o;  // per corner: the gain (with attenuation) and the offset
      std::array<Eigen::Vector2d, 3> t;  // in the chart's patch
    };
    std::vector<Corners> corners(chart.faces.size());
    for (size_t i = 0; i < chart.faces.size(); ++i) {
      const int f = chart.faces[i];
      for (int j = 0; j < 3; ++j) {
        const int q = sample_of(faces[f][j]);
        for (int ch = 0; ch < 3; ++ch) corners[i].m[j][ch] = static_cast<float>(gain[c][ch]) * samples[q].attenuation[ch];
        corners[i].o[j] = offset[q];
        corners[i].t[j] = atlas_point(chart, corner_px[f][j]) - Eigen::Vector2d(chart.rect.x, chart.rect.y);
      }
    }
    cv::Mat covered(dst.size(), CV_8U, cv::Scalar(0));
    for (const bool gutter : {false, true}) {
      for (const Corners& corner : corners) {
        const auto& [m, o, t] = corner;
        RasterTriangle(
            t[0], t[1], t[2], dst.cols, dst.rows,
            [&](int x, int y, double w0, double w1, double w2) {
              if (gutter && covered.at<uint8_t>(y, x) == 1) return;
              const cv::Vec3b& in = raw.at<cv::Vec3b>(y, x);
              cv::Vec3b& out = dst.at<cv::Vec3b>(y, x);
              for (int ch = 0; ch < 3; ++ch) {
                const double mul = w0 * m[0][ch] + w1 * m[1][ch] + w2 * m[2][ch];
                const double add = w0 * o[0][ch] + w1 * o[1][ch] + w2 * o[2][ch];
                out[ch] = cv::saturate_cast<uint8_t>(in[ch] * mul + add);
              }
              if (!gutter) covered.at<uint8_t>(y, x) = 1;
            },
            gutter ? 1.5 : 0);
      }
    }
  });
  result.seam_step_levelled = seam_step();
  // The vertices' colours, before and after levelling.
  result.vertex_raw.assign(vertices.size(), cv::Vec3f(-1, -1, -1));
  result.vertex_levelled.assign(vertices.size(), cv::Vec3f(-1, -1, -1));
  for (size_t i = 0; i < by_vertex.size();) {
    size_t j = i;
    cv::Vec3d raw(0, 0, 0), levelled(0, 0, 0);
    while (j < by_vertex.size() && samples[by_vertex[j]].vertex == samples[by_vertex[i]].vertex) {
      const VertexSample& v = samples[by_vertex[j]];
      for (int ch = 0; ch < 3; ++ch) {
        raw[ch] += v.Corrected()[ch];
        levelled[ch] += gain[v.chart][ch] * v.Corrected()[ch] + offset[by_vertex[j]][ch];
      }
      ++j;
    }
    const int vertex = samples[by_vertex[i]].vertex;
    const double n = static_cast<double>(j - i);
    result.vertex_raw[vertex] = cv::Vec3f(raw / n);
    result.vertex_levelled[vertex] = cv::Vec3f(levelled / n);
    i = j;
  }
  result.atlas = atlas;
  return result;
}

PreviewRenderer::PreviewRenderer(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int width_px) {
  const double extent = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const double relief = std::max(hi.z() - lo.z(), 1e-6);
  exaggeration_ = std::clamp(0.15 * extent / relief, 1.0, 5.0);
  centre_ = 0.5 * (lo + hi);
  constexpr double kPi = 3.14159265358979323846;
  const double az = 200 * kPi / 180, el = 50 * kPi / 180;
  to_eye_ = Eigen::Vector3d(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
  forward_ = -to_eye_;
  right_ = forward_.cross(Eigen::Vector3d::UnitZ()).normalized();
  up_ = right_.cross(forward_);
  light_ = Eigen::Vector3d(-1, 1, 1.2).normalized();
  // The box's corners on the screen.
  screen_lo_ = Eigen::Vector2d(1e30, 1e30);
  Eigen::Vector2d screen_hi(-1e30, -1e30);
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d p((corner & 1 ? hi : lo).x(), (corner & 2 ? hi : lo).y(), (corner & 4 ? hi : lo).z());
    p -= centre_;
    p.z() *= exaggeration_;
    const Eigen::Vector2d q(p.dot(right_), p.dot(up_));
    screen_lo_ = screen_lo_.cwiseMin(q), screen_hi = screen_hi.cwiseMax(q);
  }
  margin_px_ = 0.04 * width_px;
  scale_ = (width_px - 2 * margin_px_) / std::max(screen_hi.x() - screen_lo_.x(), 1e-9);
  const int height_px = std::max(16, static_cast<int>(std::ceil((screen_hi.y() - screen_lo_.y()) * scale_ + 2 * margin_px_)));
  depth_ = cv::Mat(height_px, width_px, CV_32F, cv::Scalar(kInf));
  lit_ = cv::Mat(height_px, width_px, CV_32FC3, cv::Scalar(0, 0, 0));
}

Eigen::Vector3d PreviewRenderer::ScreenPoint(const Eigen::Vector3d& v) const {
  Eigen::Vector3d p = v - centre_;
  p.z() *= exaggeration_;
  return Eigen::Vector3d(margin_px_ + (p.dot(right_) - screen_lo_.x()) * scale_,
                         depth_.rows - margin_px_ - (p.dot(up_) - screen_lo_.y()) * scale_, p.dot(forward_));
}

void PreviewRenderer::Draw(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                           const TextureResult& texture) {
  std::vector<Eigen::Vector3d> screen(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) screen[i] = ScreenPoint(vertices[i]);
  const cv::Mat& atlas = texture.atlas;
  for (size_t f = 0; f < faces.size(); ++f) {
    const std::array<int, 3>& t = faces[f];
    Eigen::Vector3d a = vertices[t[0]], b = vertices[t[1]], c = vertices[t[2]];
    a.z() *= exaggeration_, b.z() *= exaggeration_, c.z() *= exaggeration_;
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    if (n.dot(to_eye_) <= 0) continue;
    const double shade = 0.45 + 0.55 * std::max(0.0, n.dot(light_));
    const std::array<Eigen::Vector2f, 3>& uv = texture.uv[f];
    RasterTriangle(screen[t[0]].head<2>(), screen[t[1]].head<2>(), screen[t[2]].head<2>(), depth_.cols, depth_.rows,
                   [&](int x, int y, double w0, double w1, double w2) {
                     const float z = static_cast<float>(w0 * screen[t[0]].z() + w1 * screen[t[1]].z() +
                                                        w2 * screen[t[2]].z());
                     float& dz = depth_.at<float>(y, x);
                     if (z >= dz) return;
                     dz = z;
                     const double u = w0 * uv[0].x() + w1 * uv[1].x() + w2 * uv[2].x();
                     const double v = w0 * uv[0].y() + w1 * uv[1].y() + w2 * uv[2].y();
                     const cv::Vec3f colour = BilinearBgr(atlas, u * atlas.cols - 0.5, (1 - v) * atlas.rows - 0.5);
                     cv::Vec3f& out = lit_.at<cv::Vec3f>(y, x);
                     for (int ch = 0; ch < 3; ++ch) out[ch] = static_cast<float>(colour[ch] * shade);
                   });
  }
}

cv::Mat PreviewRenderer::Image() const {
  // Levels stretched so that the 99th percentile of the mesh's brightest
  // channel is near white (seafloor images are dark), at most 4x.
  std::vector<float> bright;
  for (int y = 0; y < depth_.rows; ++y)
    for (int x = 0; x < depth_.cols; ++x)
      if (std::isfinite(depth_.at<float>(y, x))) {
        const cv::Vec3f& c = lit_.at<cv::Vec3f>(y, x);
        bright.push_back(std::max({c[0], c[1], c[2]}));
      }
  double stretch = 1;
  if (!bright.empty()) {
    std::nth_element(bright.begin(), bright.begin() + bright.size() * 99 / 100, bright.end());
    stretch = std::clamp(240.0 / std::max(1.f, bright[bright.size() * 99 / 100]), 1.0, 4.0);
  }
  cv::Mat image(depth_.rows, depth_.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y < depth_.rows; ++y)
    for (int x = 0; x < depth_.cols; ++x)
      if (std::isfinite(depth_.at<float>(y, x))) {
        const cv::Vec3f& c = lit_.at<cv::Vec3f>(y, x);
        cv::Vec3b& out = image.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) out[ch] = cv::saturate_cast<uint8_t>(c[ch] * stretch);
      }
  return image;
}

}  // namespace seamap::mesh
