#include "texture.h"

#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <unordered_map>

#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/core/image.h"
#include "seamap/core/parallel.h"
#include "seamap/core/progress.h"
#include "texture_levelling.h"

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

// Per face: its centroid and front normal; and what the face grid needs.
struct FaceGeometry {
  std::vector<Eigen::Vector3d> centroid, normal;
  double reach = 0;      // north-east radius about a view's centre that holds every face it may see
  double mean_edge = 0;  // of the faces' first edges
};

FaceGeometry FaceGeometryOf(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                            const PinholeCamera& cam, const std::vector<CameraView>& views) {
  const int num_faces = static_cast<int>(faces.size());
  FaceGeometry geometry;
  geometry.centroid.resize(faces.size());
  geometry.normal.resize(faces.size());
  double max_depth = -1e30;
  for (const Eigen::Vector3d& v : vertices) max_depth = std::max(max_depth, v.z());
  for (int f = 0; f < num_faces; ++f) {
    const Eigen::Vector3d &a = vertices[faces[f][0]], &b = vertices[faces[f][1]], &c = vertices[faces[f][2]];
    geometry.centroid[f] = (a + b + c) / 3.0;
    geometry.normal[f] = (b - a).cross(c - a).normalized();
    geometry.mean_edge += (b - a).norm() / std::max(1, num_faces);
  }
  const double half_diagonal = 0.5 * std::hypot(cam.width, cam.height) / cam.fx;
  for (const CameraView& v : views) {
    geometry.reach = std::max(geometry.reach, 1.5 * (max_depth - v.centre.z()) * half_diagonal);
  }
  return geometry;
}

// A view's projection of the faces near it (`near`): per face its corners'
// image points and whether all three are in front of the camera, and the
// depth buffer (d x d image pixels per cell) of those that are.
struct ViewProjection {
  std::vector<std::array<Eigen::Vector2d, 3>> px;
  std::vector<char> usable;
  cv::Mat zbuf;
};

ViewProjection ProjectFaces(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                            const PinholeCamera& cam, const CameraView& view, const std::vector<int>& near, int d) {
  const int zw = (cam.width + d - 1) / d, zh = (cam.height + d - 1) / d;
  ViewProjection projection;
  cv::Mat& zbuf = projection.zbuf;
  std::vector<std::array<Eigen::Vector2d, 3>>& px = projection.px;
  zbuf = cv::Mat(zh, zw, CV_32F, cv::Scalar(kInf));
  px.resize(near.size());
  projection.usable.assign(near.size(), 0);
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
    projection.usable[i] = 1;
    const Eigen::Vector2d a = (px[i][0] + Eigen::Vector2d(0.5, 0.5)) / d,
                          b = (px[i][1] + Eigen::Vector2d(0.5, 0.5)) / d,
                          c = (px[i][2] + Eigen::Vector2d(0.5, 0.5)) / d;
    RasterTriangle(a, b, c, zw, zh, [&](int x, int y, double w0, double w1, double w2) {
      const float z = static_cast<float>(1 / (w0 * inv_z[0] + w1 * inv_z[1] + w2 * inv_z[2]));
      float& cell = zbuf.at<float>(y, x);
      cell = std::min(cell, z);
    });
  }
  return projection;
}

// An image's sharpness: the standard deviation of its grey levels' Laplacian
// (at least sqrt(1e-3)).
double Sharpness(const std::string& image_path) {
  cv::Mat grey = ReadImage(image_path, cv::IMREAD_GRAYSCALE), lap;
  cv::Laplacian(grey, lap, CV_32F);
  cv::Scalar mean, sd;
  cv::meanStdDev(lap, mean, sd);
  return std::sqrt(std::max(1e-3, sd[0] * sd[0]));
}

// Appends to `out` view k's visible faces with their scores: projected area,
// the off-axis angle (lenses and lights fall off), distance to the image
// border and the image's sharpness. A face is visible when three of four
// points on it are not behind the depth buffer of everything the view sees.
void ScoreView(int k, const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
               const PinholeCamera& cam, const CameraView& view, const FaceGeometry& geometry, const FaceGrid& grid,
               const TextureSettings& s, std::vector<Candidate>* out) {
  std::vector<int> near;
  grid.Query(view.centre, geometry.reach, &near);
  if (near.empty()) return;
  const int d = s.visibility_downsample;
  const double feather_px = 0.1 * std::min(cam.width, cam.height);
  const ViewProjection projection = ProjectFaces(vertices, faces, cam, view, near, d);
  const std::vector<std::array<Eigen::Vector2d, 3>>& px = projection.px;
  const cv::Mat& zbuf = projection.zbuf;
  const double sharpness = Sharpness(view.image);
  const std::vector<Eigen::Vector3d>& centroid = geometry.centroid;
  for (size_t i = 0; i < near.size(); ++i) {
    if (!projection.usable[i]) continue;
    const int f = near[i];
    if (geometry.normal[f].dot(view.centre - centroid[f]) <= 0) continue;  // seen from behind
    double border = 1e30;
    for (const Eigen::Vector2d& p : px[i]) {
      border = std::min({border, p.x() + 0.5, p.y() + 0.5, cam.width - 0.5 - p.x(), cam.height - 0.5 - p.y()});
    }
    if (border < 2) continue;
    int seen = 0;
    for (int q = 0; q < 4; ++q) {
      Eigen::Vector3d p = centroid[f];
      if (q < 3)
        p = 0.6 * vertices[faces[f][q]] + 0.2 * (vertices[faces[f][(q + 1) % 3]] + vertices[faces[f][(q + 2) % 3]]);
      const Eigen::Vector3d pc = view.camera_from_world * p;
      const Eigen::Vector2d pp = (cam.Project(pc) + Eigen::Vector2d(0.5, 0.5)) / d;
      const int x = std::clamp(static_cast<int>(pp.x()), 0, zbuf.cols - 1),
                y = std::clamp(static_cast<int>(pp.y()), 0, zbuf.rows - 1);
      const double tolerance = s.depth_tolerance_m + 1.5 * d * pc.z() / cam.fx;
      if (pc.z() <= zbuf.at<float>(y, x) + tolerance) ++seen;
    }
    if (seen < 3) continue;
    const Eigen::Vector2d e1 = px[i][1] - px[i][0], e2 = px[i][2] - px[i][0];
    const double area = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
    const double cos_axis = (view.camera_from_world * centroid[f]).normalized().z();
    const double score = area * std::pow(cos_axis, 4) * std::min(1.0, border / feather_px) * sharpness;
    if (score > 0) out->push_back({f, k, static_cast<float>(score)});
  }
}

// 1. Every view's visible faces with their scores (ScoreView), per view; the
// views in parallel.
std::vector<std::vector<Candidate>> ScoreViews(const std::vector<Eigen::Vector3d>& vertices,
                                               const std::vector<std::array<int, 3>>& faces, const PinholeCamera& cam,
                                               const std::vector<CameraView>& views, const FaceGeometry& geometry,
                                               const TextureSettings& s) {
  const FaceGrid grid(geometry.centroid, std::max(geometry.reach / 2, 4 * geometry.mean_edge + 1e-6));
  std::vector<std::vector<Candidate>> per_view(views.size());
  std::optional<Progress> progress;
  if (s.show_progress) progress.emplace("texture views", static_cast<int64_t>(views.size()));
  std::mutex progress_mutex;
  ParallelFor(static_cast<int>(views.size()), s.threads, [&](int k, int) {
    {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      if (progress) progress->Tick();
    }
    ScoreView(k, vertices, faces, cam, views[k], geometry, grid, s, &per_view[k]);
  });
  if (progress) progress->Finish();
  return per_view;
}

// Candidates per face in compressed rows (face f's are cand[start[f]] to
// cand[start[f + 1] - 1]), best first.
struct FaceCandidates {
  std::vector<int> start;
  std::vector<Candidate> cand;
};

FaceCandidates CandidatesPerFace(std::vector<std::vector<Candidate>> per_view, int num_faces) {
  FaceCandidates rows;
  std::vector<int>& start = rows.start;
  std::vector<Candidate>& cand = rows.cand;
  start.assign(static_cast<size_t>(num_faces) + 1, 0);
  for (const auto& v : per_view)
    for (const Candidate& c : v) ++start[c.face + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  cand.resize(static_cast<size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& v : per_view)
    for (const Candidate& c : v) cand[fill[c.face]++] = c;
  per_view.clear();
  per_view.shrink_to_fit();
  for (int f = 0; f < num_faces; ++f) {
    std::stable_sort(cand.begin() + start[f], cand.begin() + start[f + 1],
                     [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  }
  return rows;
}

// Face adjacency across edges: per face and corner j, the face across the
// edge j -> j + 1 (-1: none).
std::vector<std::array<int, 3>> FaceNeighbours(const std::vector<std::array<int, 3>>& faces) {
  const int num_faces = static_cast<int>(faces.size());
  std::vector<std::array<int, 3>> neighbour(faces.size(), {-1, -1, -1});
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
  return neighbour;
}

// 2. Labels, the view per face (-1: none): the best view, then a few sweeps
// that trade score for fewer chart boundaries (iterated conditional modes on
// a Potts model).
std::vector<int> LabelFaces(const FaceCandidates& rows, const std::vector<std::array<int, 3>>& neighbour,
                            double smoothness) {
  const int num_faces = static_cast<int>(neighbour.size());
  const std::vector<int>& start = rows.start;
  const std::vector<Candidate>& cand = rows.cand;
  std::vector<int> label(neighbour.size(), -1);
  for (int f = 0; f < num_faces; ++f) {
    if (start[f + 1] > start[f]) label[f] = cand[start[f]].view;
  }
  for (int sweep = 0; sweep < 5 && smoothness > 0; ++sweep) {
    int changed = 0;
    for (int f = 0; f < num_faces; ++f) {
      if (start[f + 1] == start[f]) continue;
      const double best = cand[start[f]].score;
      double best_cost = 1e300;
      int best_view = label[f];
      for (int i = start[f]; i < start[f + 1]; ++i) {
        double cost = -std::log(cand[i].score / best);
        for (const int g : neighbour[f]) {
          if (g >= 0 && label[g] != cand[i].view) cost += smoothness;
        }
        if (cost < best_cost - 1e-12) best_cost = cost, best_view = cand[i].view;
      }
      if (best_view != label[f]) label[f] = best_view, ++changed;
    }
    if (changed == 0) break;
  }
  return label;
}

// The chart `index` grown from face f: the faces connected to it across
// edges that have its label; marks them in `chart_of`.
Chart GrowChart(int f, int index, const std::vector<int>& label, const std::vector<std::array<int, 3>>& neighbour,
                std::vector<int>* chart_of) {
  Chart chart;
  chart.view = label[f];
  std::vector<int> stack = {f};
  (*chart_of)[f] = index;
  while (!stack.empty()) {
    const int g = stack.back();
    stack.pop_back();
    chart.faces.push_back(g);
    for (const int h : neighbour[g]) {
      if (h >= 0 && (*chart_of)[h] < 0 && label[h] == chart.view) {
        (*chart_of)[h] = index;
        stack.push_back(h);
      }
    }
  }
  return chart;
}

// 3. Charts: connected faces of one view; `chart_of` gets each face's chart
// (-1: none).
std::vector<Chart> BuildCharts(const std::vector<int>& label, const std::vector<std::array<int, 3>>& neighbour,
                               std::vector<int>* chart_of) {
  chart_of->assign(label.size(), -1);
  std::vector<Chart> charts;
  for (int f = 0; f < static_cast<int>(label.size()); ++f) {
    if (label[f] < 0 || (*chart_of)[f] >= 0) continue;
    charts.push_back(GrowChart(f, static_cast<int>(charts.size()), label, neighbour, chart_of));
  }
  return charts;
}

// Sets each chart's roi (the box of its faces' corners in its view's image,
// padded, within the image); returns each corner's image point in its face's
// view (set for the faces of a chart).
std::vector<std::array<Eigen::Vector2f, 3>> FrameCharts(const std::vector<Eigen::Vector3d>& vertices,
                                                        const std::vector<std::array<int, 3>>& faces,
                                                        const PinholeCamera& cam, const std::vector<CameraView>& views,
                                                        std::vector<Chart>* charts) {
  std::vector<std::array<Eigen::Vector2f, 3>> corner_px(faces.size());
  for (Chart& chart : *charts) {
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
    chart.roi =
        cv::Rect(cv::Point(static_cast<int>(std::floor(x0)) - kPad, static_cast<int>(std::floor(y0)) - kPad),
                 cv::Point(static_cast<int>(std::ceil(x1)) + kPad + 1, static_cast<int>(std::ceil(y1)) + kPad + 1)) &
        cv::Rect(0, 0, cam.width, cam.height);
  }
  return corner_px;
}

struct AtlasSize {
  double scale;  // texels per image pixel
  int width, height;
};

// 4. The atlas: sets the charts' rects (packed at the finest scale that fits
// atlas_max_px) and their scales; the corner (4 x 4 texels) is left for the
// grey of faces no view sees. Throws Error when no scale fits.
AtlasSize PackCharts(const TextureSettings& s, std::vector<Chart>* charts) {
  constexpr int kReserved = 4;
  double scale = s.texel_scale;
  int width = 0, height = -1;
  for (int attempt = 0; attempt < 60; ++attempt, scale *= 0.92) {
    double total = kReserved * kReserved;
    int widest = kReserved;
    for (Chart& chart : *charts) {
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
    height = Pack(charts, width, kReserved);
    if (height > 0 && height <= s.atlas_max_px) break;
    height = -1;
  }
  if (height < 0)
    throw Error("mesh texture: the charts do not fit an atlas of " + std::to_string(s.atlas_max_px) + " px");
  height = std::max(height, kReserved);
  height = (height + 3) / 4 * 4;
  for (Chart& chart : *charts) {
    chart.sx = static_cast<double>(chart.rect.width) / chart.roi.width;
    chart.sy = static_cast<double>(chart.rect.height) / chart.roi.height;
  }
  return {scale, width, height};
}

// Sets result->uv from the charts' places in a width x height atlas (faces
// no view sees on the grey corner) and counts the textured faces.
void AssignUv(const std::vector<int>& label, const std::vector<int>& chart_of, const std::vector<Chart>& charts,
              const std::vector<std::array<Eigen::Vector2f, 3>>& corner_px, int width, int height,
              TextureResult* result) {
  result->uv.resize(label.size());
  const Eigen::Vector2f grey_uv(2.f / width, 1.f - 2.f / height);
  for (int f = 0; f < static_cast<int>(label.size()); ++f) {
    if (label[f] < 0) {
      result->uv[f] = {grey_uv, grey_uv, grey_uv};
      continue;
    }
    ++result->textured_faces;
    const Chart& chart = charts[chart_of[f]];
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector2d t = AtlasPoint(chart, corner_px[f][j]);
      result->uv[f][j] = Eigen::Vector2f(static_cast<float>(t.x() / width), static_cast<float>(1 - t.y() / height));
    }
  }
}

// One sample per chart and vertex of its faces (colour not read yet), by
// chart, then vertex.
std::vector<VertexSample> ChartVertexSamples(const std::vector<Chart>& charts,
                                             const std::vector<std::array<int, 3>>& faces) {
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
  return samples;
}

// Where each chart's samples start (and, last, where they end).
std::vector<int> SampleStart(const std::vector<VertexSample>& samples, int num_charts) {
  std::vector<int> sample_start(static_cast<size_t>(num_charts) + 1, 0);
  for (const VertexSample& v : samples) ++sample_start[v.chart + 1];
  std::partial_sum(sample_start.begin(), sample_start.end(), sample_start.begin());
  return sample_start;
}

// Reads samples [first, last) (of one chart) from its view's image: the
// colour about the vertex and the colour correction's factor there.
void SampleColours(const cv::Mat& image, const CameraView& view, const std::vector<Eigen::Vector3d>& vertices,
                   const PinholeCamera& cam, const TextureSettings& s, int first, int last,
                   std::vector<VertexSample>* samples) {
  for (int q = first; q < last; ++q) {
    VertexSample& v = (*samples)[q];
    const Eigen::Vector3d pc = view.camera_from_world * vertices[v.vertex];
    v.colour = WindowMean(image, cam.Project(pc).cast<float>());
    for (int ch = 0; ch < 3; ++ch) {
      v.attenuation[ch] =
          static_cast<float>(std::exp(s.attenuation_bgr_per_m[ch] * (pc.norm() - s.attenuation_median_range_m)));
    }
  }
}

// 5. Cuts the charts from their images into the atlas (view by view in
// parallel, each image read once) and samples each chart's colour at its
// vertices.
void CutCharts(const std::vector<Eigen::Vector3d>& vertices, const PinholeCamera& cam,
               const std::vector<CameraView>& views, const std::vector<Chart>& charts,
               const std::vector<int>& sample_start, const TextureSettings& s, double scale, cv::Mat* atlas,
               std::vector<VertexSample>* samples) {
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
      cv::Mat dst = (*atlas)(chart.rect);
      if (chart.rect.size() == chart.roi.size()) {
        image(chart.roi).copyTo(dst);
      } else {
        cv::resize(image(chart.roi), dst, chart.rect.size(), 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
      }
      SampleColours(image, views[k], vertices, cam, s, sample_start[c], sample_start[c + 1], samples);
    }
  });
}

}  // namespace

Eigen::Vector2d AtlasPoint(const Chart& chart, const Eigen::Vector2f& p) {
  return Eigen::Vector2d(chart.rect.x + (p.x() - chart.roi.x + 0.5) * chart.sx,
                         chart.rect.y + (p.y() - chart.roi.y + 0.5) * chart.sy);
}

TextureResult TextureFaces(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& faces,
                           const PinholeCamera& cam, const std::vector<CameraView>& views, const TextureSettings& s,
                           const std::vector<cv::Vec3f>* anchors) {
  TextureResult result;
  const FaceGeometry geometry = FaceGeometryOf(vertices, faces, cam, views);
  const FaceCandidates candidates =
      CandidatesPerFace(ScoreViews(vertices, faces, cam, views, geometry, s), static_cast<int>(faces.size()));
  const std::vector<std::array<int, 3>> neighbour = FaceNeighbours(faces);
  result.face_view = LabelFaces(candidates, neighbour, s.smoothness);
  const std::vector<int>& label = result.face_view;

  std::vector<int> chart_of;
  std::vector<Chart> charts = BuildCharts(label, neighbour, &chart_of);
  const int num_charts = static_cast<int>(charts.size());
  result.charts = num_charts;
  const std::vector<std::array<Eigen::Vector2f, 3>> corner_px = FrameCharts(vertices, faces, cam, views, &charts);

  const AtlasSize size = PackCharts(s, &charts);
  result.texel_scale = size.scale;
  cv::Mat atlas(size.height, size.width, CV_8UC3, cv::Scalar(128, 128, 128));
  AssignUv(label, chart_of, charts, corner_px, size.width, size.height, &result);

  std::vector<VertexSample> samples = ChartVertexSamples(charts, faces);
  const std::vector<int> sample_start = SampleStart(samples, num_charts);
  CutCharts(vertices, cam, views, charts, sample_start, s, size.scale, &atlas, &samples);
  const std::vector<std::pair<int, int>> seam_edges = SeamEdges(neighbour, label, chart_of);
  result.seam_step_raw = SeamStep(seam_edges, faces, neighbour, result.uv, atlas);

  const std::vector<int> by_vertex = SamplesByVertex(samples);
  Levelling levelling;
  levelling.gain = FitChartGains(samples, by_vertex, num_charts, anchors, s.level_seams);
  levelling.offset = s.level_seams ? SeamOffsets(samples, by_vertex, levelling.gain, anchors)
                                   : std::vector<cv::Vec3f>(samples.size(), cv::Vec3f(0, 0, 0));
  levelling.patch_atten = PatchAttenuation(samples, sample_start, num_charts);
  ParallelFor(num_charts, s.threads,
              [&](int c, int) { LevelChart(c, charts, faces, corner_px, samples, sample_start, levelling, &atlas); });
  result.seam_step_levelled = SeamStep(seam_edges, faces, neighbour, result.uv, atlas);
  VertexColours(samples, by_vertex, levelling, vertices.size(), &result);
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
