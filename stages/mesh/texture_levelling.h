// Internal to the mesh texture (texture.cc): its charts and their samples
// at the vertices, and its last phase, the seams: their metric, and their
// levelling (a gain per chart, per-vertex offsets, the charts corrected in
// the atlas, the vertices' colours before and after).
#pragma once

#include <array>
#include <cstddef>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "texture.h"

namespace seamap::mesh {

// Connected faces of one view: their box in its image and their place in
// the atlas (sx, sy: texels per image pixel along each axis).
struct Chart {
  int view = -1;
  std::vector<int> faces;
  cv::Rect roi;   // in the image
  cv::Rect rect;  // in the atlas
  double sx = 1, sy = 1;
};

// A chart's colour at one of its vertices.
struct VertexSample {
  int vertex, chart;
  cv::Vec3f colour;       // the image's, about the vertex
  cv::Vec3f attenuation;  // the colour correction's factor there
  cv::Vec3f Corrected() const { return colour.mul(attenuation); }
};

// An image point of a chart's view in the atlas, in texel coordinates (edges
// at integers).
Eigen::Vector2d AtlasPoint(const Chart& chart, const Eigen::Vector2f& p);

// Seam edges (faces of two charts), for the seam metric: (face, corner j:
// the edge j -> j + 1), each edge once.
std::vector<std::pair<int, int>> SeamEdges(const std::vector<std::array<int, 3>>& neighbour,
                                           const std::vector<int>& label, const std::vector<int>& chart_of);

// The median |colour difference| (mean of B, G, R) in the atlas across the
// seam edges, at their midpoints.
double SeamStep(const std::vector<std::pair<int, int>>& seam_edges, const std::vector<std::array<int, 3>>& faces,
                const std::vector<std::array<int, 3>>& neighbour, const std::vector<std::array<Eigen::Vector2f, 3>>& uv,
                const cv::Mat& atlas);

// 6. Levelling: a gain per chart and channel so that the charts meeting at
// a vertex agree there (least squares, a weak pull towards 1), then at
// each seam vertex the remaining difference to the charts' mean, blended
// over the faces to zero at the chart's other vertices.

// The samples' indices by vertex (by chart within a vertex).
std::vector<int> SamplesByVertex(const std::vector<VertexSample>& samples);

// The gain per chart and channel (in [0.5, 2]; 1 without levelling or when
// there is nothing to level against).
std::vector<cv::Vec3d> FitChartGains(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                                     int num_charts, const std::vector<cv::Vec3f>* anchors, bool level_seams);

// Per (chart, vertex) sample: the offset that levels the seams (OffsetVertex;
// zero where none does).
std::vector<cv::Vec3f> SeamOffsets(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                                   const std::vector<cv::Vec3d>& gain, const std::vector<cv::Vec3f>* anchors);

// Per chart: the colour correction at its median range, which the whole
// patch (its gutter too) takes.
std::vector<cv::Vec3f> PatchAttenuation(const std::vector<VertexSample>& samples, const std::vector<int>& sample_start,
                                        int num_charts);

// What levelling applies: per chart its gain and the colour correction of
// its patch, per sample its offset.
struct Levelling {
  std::vector<cv::Vec3d> gain;
  std::vector<cv::Vec3f> offset;
  std::vector<cv::Vec3f> patch_atten;
};

// Levels chart c in the atlas: the whole patch (its gutter too) by the
// chart's gain, then every face's texels by the interpolated per-vertex
// correction.
void LevelChart(int c, const std::vector<Chart>& charts, const std::vector<std::array<int, 3>>& faces,
                const std::vector<std::array<Eigen::Vector2f, 3>>& corner_px, const std::vector<VertexSample>& samples,
                const std::vector<int>& sample_start, const Levelling& levelling, cv::Mat* atlas);

// Sets result->vertex_raw and vertex_levelled: each vertex's colour before
// and after levelling (the mean over its charts; -1 where no chart holds it).
void VertexColours(const std::vector<VertexSample>& samples, const std::vector<int>& by_vertex,
                   const Levelling& levelling, size_t num_vertices, TextureResult* result);

}  // namespace seamap::mesh
