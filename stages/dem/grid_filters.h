// Internal to the DEM's gridding (grid.cc): the filters of a tile's bands
// (median filter of spikes, hole filling), its traversability classes and
// the merged DEM's colour-relief preview.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "grid.h"

namespace seamap::dem {

// The bands of a tile (before its class band) and of the merged DEM.
enum Band { kElevation = 0, kSigma = 1, kCount = 2, kSource = 3 };

// Median filter of isolated spikes (|z - median| > 3 sigma) and hole filling
// on a window with its halo, valid over `inner`; the changes inside
// `counted` are counted.
void PostProcess(const GridSpec& spec, std::vector<cv::Mat>* bands, const cv::Rect& inner, const cv::Rect& counted,
                 long* median_count, long* filled_count);

// Slope and roughness class of each inner cell from a window plane fit.
cv::Mat Traversability(const GridSpec& spec, const cv::Mat& z, const cv::Rect& inner);

// A colour-relief preview: elevation (turbo, 2nd..98th percentile) shaded by
// the hillshade, transparent where there is no data.
void WritePreview(const cv::Mat& elevation, const cv::Mat& shade, const fs::path& path);

}  // namespace seamap::dem
