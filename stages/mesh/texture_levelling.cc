#include "texture_levelling.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Sparse>
#include <spdlog/spdlog.h>

#include "seamap/core/image.h"

namespace seamap::mesh {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// A face's texture coordinate at one of its vertices (at its first corner
// when the vertex is not one of them).
Eigen::Vector2f UvAt(const std::array<int, 3>& face, const std::array<Eigen::Vector2f, 3>& uv, int vertex) {
  for (int q = 0; q < 3; ++q)
    if (face[q] == vertex) return uv[q];
  return uv[0];
}

// The largest colour step (in logarithms) levelling bridges.
constexpr double kMaxLogStep = 0.4;

// The colour the levelling matches at vertex v, or null.
const cv::Vec3f* AnchorOf(const std::vector<cv::Vec3f>* anchors, int v) {
  return anchors && !anchors->empty() && (*anchors)[v][0] >= 0 ? &(*anchors)[v] : nullptr;
}

// Per pair of samples of one vertex next in `by_vertex`, in channel ch:
// (chart a, chart b, log y_a - log y_b), where the step is one of light.
std::vector<std::array<double, 3>> SeamLogSteps(const std::vector<VertexSample>& samples,
                                                const std::vector<int>& by_vertex, int ch) {
  std::vector<std::array<double, 3>> pairs;
  for (size_t i = 0; i + 1 < by_vertex.size(); ++i) {
    const VertexSample &a = samples[by_vertex[i]], &b = samples[by_vertex[i + 1]];
    if (a.vertex != b.vertex) continue;
    const double d = std::log(std::max(1.f, a.Corrected()[ch])) - std::log(std::max(1.f, b.Corrected()[ch]));
    // (Colours 50 % apart are different surface, not different light.)
    if (std::abs(d) <= kMaxLogStep) pairs.push_back({double(a.chart), double(b.chart), d});
  }
  return pairs;
}

// Per sample of an anchored vertex, in channel ch: (chart, log y - log
// anchor), where the step is one of light.
std::vector<std::array<double, 2>> AnchorLogSteps(const std::vector<VertexSample>& samples,
                                                  const std::vector<cv::Vec3f>* anchors, int ch) {
  std::vector<std::array<double, 2>> fixed;
  for (const VertexSample& v : samples) {
    const cv::Vec3f* anchor = AnchorOf(anchors, v.vertex);
    if (!anchor) continue;
    const double d = std::log(std::max(1.f, v.Corrected()[ch])) - std::log(std::max(1.f, (*anchor)[ch]));
    if (std::abs(d) <= kMaxLogStep) fixed.push_back({double(v.chart), d});
  }
  return fixed;
}

// The log gains of one channel. In logarithms, so that the fit does not
// shrink every gain: per seam vertex (log g_a + log y_a - log g_b - log
// y_b)^2, per anchored vertex (log g_a + log y_a - log anchor)^2, and (log
// g_a)^2 per chart; reweighted (Cauchy, 5 %) so that a texture edge the two
// views sample a little apart does not count as light.
Eigen::VectorXd SolveLogGains(const std::vector<std::array<double, 3>>& pairs,
                              const std::vector<std::array<double, 2>>& fixed, int num_charts) {
  constexpr double kScale = 0.05, kAnchorWeight = 4;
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
  return log_gain;
}

// Sets the offsets of the samples of the vertex whose run in `by_vertex`
// starts at i: the difference between the charts' mean (or the anchor) and
// each chart's gained colour, when two charts or an anchor meet there and
// agree; returns where the next vertex's run starts.
size_t OffsetVertex(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex, size_t i,
                    const std::vector<cv::Vec3d>& gain, const std::vector<cv::Vec3f>* anchors,
                    std::vector<cv::Vec3f>* offset) {
  size_t j = i;
  cv::Vec3d mean(0, 0, 0);
  while (j < by_vertex.size() && samples[by_vertex[j]].vertex == samples[by_vertex[i]].vertex) {
    const VertexSample& v = samples[by_vertex[j]];
    for (int ch = 0; ch < 3; ++ch) mean[ch] += gain[v.chart][ch] * v.Corrected()[ch];
    ++j;
  }
  mean /= static_cast<double>(std::max<size_t>(1, j - i));
  const cv::Vec3f* anchor = AnchorOf(anchors, samples[by_vertex[i]].vertex);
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
        (*offset)[by_vertex[q]][ch] = static_cast<float>(mean[ch] - gain[v.chart][ch] * v.Corrected()[ch]);
      }
    }
  }
  return j;
}

// A chart face's corners: per corner the gain (with attenuation) and the
// offset, and its point in the chart's patch.
struct FaceCorners {
  std::array<cv::Vec3f, 3> m, o;
  std::array<Eigen::Vector2d, 3> t;
};

// The index of chart c's sample of a vertex.
int SampleOf(const std::vector<VertexSample>& samples, const std::vector<int>& sample_start, int c, int vertex) {
  const auto first = samples.begin() + sample_start[c], last = samples.begin() + sample_start[c + 1];
  const auto it = std::lower_bound(first, last, vertex, [](const VertexSample& a, int v) { return a.vertex < v; });
  return static_cast<int>(it - samples.begin());
}

// The corners of chart c's faces.
std::vector<FaceCorners> ChartCorners(int c, const Chart& chart, const std::vector<std::array<int, 3>>& faces,
                                      const std::vector<std::array<Eigen::Vector2f, 3>>& corner_px,
                                      const std::vector<VertexSample>& samples, const std::vector<int>& sample_start,
                                      const Levelling& levelling) {
  std::vector<FaceCorners> corners(chart.faces.size());
  for (size_t i = 0; i < chart.faces.size(); ++i) {
    const int f = chart.faces[i];
    for (int j = 0; j < 3; ++j) {
      const int q = SampleOf(samples, sample_start, c, faces[f][j]);
      for (int ch = 0; ch < 3; ++ch) {
        corners[i].m[j][ch] = static_cast<float>(levelling.gain[c][ch]) * samples[q].attenuation[ch];
      }
      corners[i].o[j] = levelling.offset[q];
      corners[i].t[j] = AtlasPoint(chart, corner_px[f][j]) - Eigen::Vector2d(chart.rect.x, chart.rect.y);
    }
  }
  return corners;
}

// A texel `in` by the corners' gains m and offsets o, interpolated with the
// weights w0, w1, w2.
void CorrectTexel(const cv::Vec3b& in, const std::array<cv::Vec3f, 3>& m, const std::array<cv::Vec3f, 3>& o, double w0,
                  double w1, double w2, cv::Vec3b* out) {
  for (int ch = 0; ch < 3; ++ch) {
    const double mul = w0 * m[0][ch] + w1 * m[1][ch] + w2 * m[2][ch];
    const double add = w0 * o[0][ch] + w1 * o[1][ch] + w2 * o[2][ch];
    (*out)[ch] = cv::saturate_cast<uint8_t>(in[ch] * mul + add);
  }
}

// Corrects a chart's patch `dst` from its uncorrected texels `raw`: the
// faces' texels, then (grown by 1.5 texels) the gutter's next to them, which
// a viewer's bilinear filter reads at the chart's edge.
void CorrectFaces(const std::vector<FaceCorners>& corners, const cv::Mat& raw, cv::Mat* dst) {
  cv::Mat covered(dst->size(), CV_8U, cv::Scalar(0));
  for (const bool gutter : {false, true}) {
    for (const FaceCorners& corner : corners) {
      RasterTriangle(
          corner.t[0], corner.t[1], corner.t[2], dst->cols, dst->rows,
          [&](int x, int y, double w0, double w1, double w2) {
            if (gutter && covered.at<uint8_t>(y, x) == 1) return;
            CorrectTexel(raw.at<cv::Vec3b>(y, x), corner.m, corner.o, w0, w1, w2, &dst->at<cv::Vec3b>(y, x));
            if (!gutter) covered.at<uint8_t>(y, x) = 1;
          },
          gutter ? 1.5 : 0);
    }
  }
}

}  // namespace

std::vector<std::pair<int, int>> SeamEdges(const std::vector<std::array<int, 3>>& neighbour,
                                           const std::vector<int>& label, const std::vector<int>& chart_of) {
  std::vector<std::pair<int, int>> seam_edges;
  for (int f = 0; f < static_cast<int>(neighbour.size()); ++f) {
    for (int j = 0; j < 3; ++j) {
      const int g = neighbour[f][j];
      if (g > f && label[f] >= 0 && label[g] >= 0 && chart_of[f] != chart_of[g]) seam_edges.push_back({f, j});
    }
  }
  return seam_edges;
}

double SeamStep(const std::vector<std::pair<int, int>>& seam_edges, const std::vector<std::array<int, 3>>& faces,
                const std::vector<std::array<int, 3>>& neighbour, const std::vector<std::array<Eigen::Vector2f, 3>>& uv,
                const cv::Mat& atlas) {
  const int width = atlas.cols, height = atlas.rows;
  std::vector<double> steps;
  for (const auto& [f, j] : seam_edges) {
    const int g = neighbour[f][j];
    const int a = faces[f][j], b = faces[f][(j + 1) % 3];
    const Eigen::Vector2f uf = 0.5f * (UvAt(faces[f], uv[f], a) + UvAt(faces[f], uv[f], b)),
                          ug = 0.5f * (UvAt(faces[g], uv[g], a) + UvAt(faces[g], uv[g], b));
    const cv::Vec3f cf = BilinearBgr(atlas, uf.x() * width - 0.5, (1 - uf.y()) * height - 0.5);
    const cv::Vec3f cg = BilinearBgr(atlas, ug.x() * width - 0.5, (1 - ug.y()) * height - 0.5);
    steps.push_back((std::abs(cf[0] - cg[0]) + std::abs(cf[1] - cg[1]) + std::abs(cf[2] - cg[2])) / 3);
  }
  return Median(steps);
}

std::vector<int> SamplesByVertex(const std::vector<VertexSample>& samples) {
  std::vector<int> by_vertex(samples.size());
  std::iota(by_vertex.begin(), by_vertex.end(), 0);
  std::stable_sort(by_vertex.begin(), by_vertex.end(),
                   [&](int a, int b) { return samples[a].vertex < samples[b].vertex; });
  return by_vertex;
}

std::vector<cv::Vec3d> FitChartGains(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                                     int num_charts, const std::vector<cv::Vec3f>* anchors, bool level_seams) {
  std::vector<cv::Vec3d> gain(static_cast<size_t>(num_charts), cv::Vec3d(1, 1, 1));
  bool anchored = false;
  if (anchors) {
    for (const VertexSample& v : samples) anchored = anchored || AnchorOf(anchors, v.vertex);
  }
  if (level_seams && (num_charts > 1 || anchored)) {
    for (int ch = 0; ch < 3; ++ch) {
      const std::vector<std::array<double, 3>> pairs = SeamLogSteps(samples, by_vertex, ch);
      const std::vector<std::array<double, 2>> fixed = AnchorLogSteps(samples, anchors, ch);
      const Eigen::VectorXd log_gain = SolveLogGains(pairs, fixed, num_charts);
      for (int c = 0; c < num_charts; ++c) gain[c][ch] = std::clamp(std::exp(log_gain[c]), 0.5, 2.0);
    }
  }
  double lo = 1e9, hi = -1e9;
  for (const cv::Vec3d& g : gain) lo = std::min({lo, g[0], g[1], g[2]}), hi = std::max({hi, g[0], g[1], g[2]});
  spdlog::debug("texture: chart gains in [{:.3f}, {:.3f}]", lo, hi);
  return gain;
}

std::vector<cv::Vec3f> SeamOffsets(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                                   const std::vector<cv::Vec3d>& gain, const std::vector<cv::Vec3f>* anchors) {
  std::vector<cv::Vec3f> offset(samples.size(), cv::Vec3f(0, 0, 0));
  for (size_t i = 0; i < by_vertex.size();) i = OffsetVertex(samples, by_vertex, i, gain, anchors, &offset);
  return offset;
}

std::vector<cv::Vec3f> PatchAttenuation(const std::vector<VertexSample>& samples, const std::vector<int>& sample_start,
                                        int num_charts) {
  std::vector<cv::Vec3f> patch_atten(static_cast<size_t>(num_charts), cv::Vec3f(1, 1, 1));
  for (int c = 0; c < num_charts; ++c) {
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<double> a;
      for (int q = sample_start[c]; q < sample_start[c + 1]; ++q) a.push_back(samples[q].attenuation[ch]);
      patch_atten[c][ch] = static_cast<float>(Median(a));
    }
  }
  return patch_atten;
}

void LevelChart(int c, const std::vector<Chart>& charts, const std::vector<std::array<int, 3>>& faces,
                const std::vector<std::array<Eigen::Vector2f, 3>>& corner_px, const std::vector<VertexSample>& samples,
                const std::vector<int>& sample_start, const Levelling& levelling, cv::Mat* atlas) {
  const Chart& chart = charts[c];
  const std::vector<cv::Vec3d>& gain = levelling.gain;
  const std::vector<cv::Vec3f>& patch_atten = levelling.patch_atten;
  cv::Mat dst = (*atlas)(chart.rect);
  cv::Mat raw = dst.clone();
  const cv::Vec3f g(static_cast<float>(gain[c][0] * patch_atten[c][0]),
                    static_cast<float>(gain[c][1] * patch_atten[c][1]),
                    static_cast<float>(gain[c][2] * patch_atten[c][2]));
  for (int y = 0; y < dst.rows; ++y) {
    for (int x = 0; x < dst.cols; ++x) {
      cv::Vec3b& p = dst.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) p[ch] = cv::saturate_cast<uint8_t>(p[ch] * g[ch]);
    }
  }
  const std::vector<FaceCorners> corners = ChartCorners(c, chart, faces, corner_px, samples, sample_start, levelling);
  CorrectFaces(corners, raw, &dst);
}

void VertexColours(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                   const Levelling& levelling, size_t num_vertices, TextureResult* result) {
  result->vertex_raw.assign(num_vertices, cv::Vec3f(-1, -1, -1));
  result->vertex_levelled.assign(num_vertices, cv::Vec3f(-1, -1, -1));
  for (size_t i = 0; i < by_vertex.size();) {
    size_t j = i;
    cv::Vec3d raw(0, 0, 0), levelled(0, 0, 0);
    while (j < by_vertex.size() && samples[by_vertex[j]].vertex == samples[by_vertex[i]].vertex) {
      const VertexSample& v = samples[by_vertex[j]];
      for (int ch = 0; ch < 3; ++ch) {
        raw[ch] += v.Corrected()[ch];
        levelled[ch] += levelling.gain[v.chart][ch] * v.Corrected()[ch] + levelling.offset[by_vertex[j]][ch];
      }
      ++j;
    }
    const int vertex = samples[by_vertex[i]].vertex;
    const double n = static_cast<double>(j - i);
    result->vertex_raw[vertex] = cv::Vec3f(raw / n);
    result->vertex_levelled[vertex] = cv::Vec3f(levelled / n);
    i = j;
  }
}

}  // namespace seamap::mesh
