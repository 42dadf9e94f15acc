// Internal to the loops stage (loops.cc): a round's candidate pairs, from the
// images' appearance (a bag of visual words) and from the footprints at the
// graph's poses, and the hypotheses drawn from them.
#pragma once

#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "seamap/loops/loops.h"

namespace seamap::loops {

// A pair of images to verify as a loop, and why it was drawn.
struct Hypothesis {
  int from = 0, to = 0;
  double probability = NAN, similarity = NAN;
  bool appearance = false;  // from the bag of words (else from the footprints)
};

// Appearance candidates: each image's most similar images (at least
// `min_separation` apart) by the cosine of their tf-idf visual-word vectors,
// the vocabulary from k-means over every image's descriptors.
std::map<std::pair<int, int>, double> AppearanceCandidates(const LoopOptions& o, const std::vector<cv::Mat>& descriptors);

// What the footprints are computed from: the left camera (intrinsics, image
// size) and the altitude assumed where a pair has none.
struct FootprintModel {
  Eigen::Matrix3d k;
  int width = 0, height = 0;
  double median_altitude = NAN;
};

// Footprint candidates from a spatial index of the footprint centres at the
// graph's poses `g`: the pairs (a, b), b - a >= min_separation and not in
// `tested`, within reach of each other's footprint and of the poses'
// uncertainty, appended to `out`. Fills `cams` (per pair) for the overlap
// probabilities.
void FootprintCandidates(const LoopOptions& options, const MissionGraphInput& base, const FootprintModel& model,
                         const MissionGraphResult& g, const std::set<std::pair<int, int>>& tested,
                         std::vector<FootprintCamera>* cams, std::vector<std::pair<int, int>>* out);

// A round's hypotheses among the graph's cross pairs not yet tested: those
// whose footprints (`cams`, with `footprints`) overlap by min_overlap with a
// probability of at least min_probability, and in round 0 the appearance
// candidates `similar`; the most probable first, then the most similar, at
// most max_hypotheses.
std::vector<Hypothesis> Hypothesise(const LoopOptions& options, const FootprintModel& model,
                                    const MissionGraphResult& g, const std::vector<FootprintCamera>& cams,
                                    bool footprints, int round, const std::map<std::pair<int, int>, double>& similar,
                                    const std::set<std::pair<int, int>>& tested);

}  // namespace seamap::loops
