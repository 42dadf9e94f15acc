// Internal to the mission graph: the bundle adjustment's points, one per
// feature track that two pairs see (the odometry's tracks and the accepted
// loops' inlier points), triangulated at the start poses.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "seamap/formats/odometry.h"
#include "seamap/graph/mission_graph.h"

namespace seamap::mission {

using TrackObservations = std::vector<const TrackObservation*>;

// The bundle adjustment's points, from the odometry's feature tracks (and
// the loops' inlier points).
struct TrackPoints {
  std::vector<double> xyz;  // 3 per point
  std::vector<TrackObservations> kept;  // each point's observations
  std::vector<int> loop;  // per point: its loop's index in input.loops, or -1 (odometry)
  std::map<int, int> loop_points;  // per loop: its points (KeepLoopPoints)

  // Whether loop l's points replace its edge (there are enough of them).
  bool InBundle(int l, int min_loop_points) const {
    auto it = loop_points.find(l);
    return it != loop_points.end() && it->second >= min_loop_points;
  }
};

// The bundle adjustment's points (into *points, their track ids into
// result->point_tracks): one per track that at least two pairs see, the
// odometry's tracks and the accepted loops' points, at the start poses in
// `parameters`. The observations left out count in result->observations_dropped.
void TriangulateTracks(const OptimizeOptions& options, const MissionGraphInput& input,
                       const std::vector<double>& parameters, const std::string& source, TrackPoints* points,
                       MissionGraphResult* result);

// A loop's points replace its edge when there are enough of them; else
// they are left out (their observations count in result->observations_dropped).
void KeepLoopPoints(const BundleOptions& options, TrackPoints* points, MissionGraphResult* result);

}  // namespace seamap::mission
