#include "graph/mission_graph_points.h"

#include "graph/mission_costs.h"
#include "graph/mission_graph_poses.h"

#include <algorithm>
#include <cstdint>
#include <set>
#include <utility>

#include <Eigen/Core>
#include <fmt/format.h>

#include "seamap/camera/triangulation.h"
#include "seamap/core/error.h"

namespace seamap::mission {

namespace {

// The tracks by (source, id): the odometry's (source 0), then the loops' (1).
// Throws FormatError for an observation in a pair that does not exist.
std::map<std::pair<int, int64_t>, TrackObservations> TracksById(const MissionGraphInput& input, int n,
                                                                const std::string& source) {
  std::map<std::pair<int, int64_t>, TrackObservations> by_track;
  for (int from_loops = 0; from_loops < 2; ++from_loops) {
    for (const TrackObservation& o : from_loops ? input.loop_tracks : input.tracks) {
      if (o.pair < 0 || o.pair >= n) {
        throw FormatError(source, fmt::format("{}track {} observed in pair {}: expected pairs 0..{}",
                                              from_loops ? "loop " : "", o.track, o.pair, n - 1));
      }
      by_track[{from_loops, o.track}].push_back(&o);
    }
  }
  return by_track;
}

// The accepted loops' indices in `loops` by their pairs (from, to).
std::map<std::pair<int, int>, int> AcceptedLoopsByPairs(const std::vector<LoopClosure>& loops) {
  std::map<std::pair<int, int>, int> loop_of;
  for (size_t l = 0; l < loops.size(); ++l) {
    if (loops[l].accepted) loop_of[{loops[l].from, loops[l].to}] = static_cast<int>(l);
  }
  return loop_of;
}

// A loop point's loop: seen in its loop's two pairs. -1 for a loop that is
// not accepted (or not this input's).
int LoopOfPoint(const TrackObservations& obs, const std::map<std::pair<int, int>, int>& loop_of) {
  std::set<int> seen;
  for (const TrackObservation* o : obs) seen.insert(o->pair);
  auto it = seen.size() == 2 ? loop_of.find({*seen.begin(), *seen.rbegin()}) : loop_of.end();
  return it == loop_of.end() ? -1 : it->second;
}

// A track's start point: the median of each observation's stereo
// triangulation at the start poses in `parameters` (of two, their mean).
// The observations that triangulate go to *valid; false when fewer than two do.
bool StartPoint(const OptimizeOptions& options, const MissionGraphInput& input, const std::vector<double>& parameters,
                const TrackObservations& obs, Eigen::Vector3d* point, TrackObservations* valid) {
  std::vector<Eigen::Vector3d> each;
  for (const TrackObservation* o : obs) {
    const TriangulatedPoint p =
        TriangulateTwoView(input.rig.left, input.rig.right, input.rig.right_from_left, {o->u_left_px, o->v_left_px},
                           {o->u_right_px, o->v_right_px}, options.bundle.sigma_px);
    if (!p.valid) continue;
    each.push_back(LoadPose(PoseIn(parameters, o->pair)) * (input.vehicle_from_camera[o->pair] * p.point));
    valid->push_back(o);
  }
  if (each.size() < 2) return false;
  Eigen::Vector3d median = 0.5 * (each[0] + each[1]);
  for (int a = 0; a < 3 && each.size() > 2; ++a) {
    std::vector<double> c;
    for (const Eigen::Vector3d& e : each) c.push_back(e[a]);
    std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
    median[a] = c[c.size() / 2];
  }
  *point = median;
  return true;
}

// The observations of `valid` that see `point` at the start poses; those
// beyond the outlier gate are left out from the start (counted in
// *dropped). A loop point's two views are as far apart as the start poses'
// error, and a rig to refine is off, so then the gate here is 5 times wider
// (a gross outlier's only).
TrackObservations ObservationsSeeing(const OptimizeOptions& options, const MissionGraphInput& input,
                                     const std::vector<double>& parameters, const TrackObservations& valid,
                                     const Eigen::Vector3d& point, int loop, int* dropped) {
  TrackObservations seeing;
  for (const TrackObservation* o : valid) {
    const Rigid3& mount = input.vehicle_from_camera[o->pair];
    const StereoTrackCost cost{input.rig.left, input.rig.right, input.rig.right_from_left.rotation, mount.rotation,
                               input.rig.right_from_left.translation, mount.translation,
                               Eigen::Vector4d(o->u_left_px, o->v_left_px, o->u_right_px, o->v_right_px),
                               loop >= 0 ? options.bundle.loop_sigma_px : options.bundle.sigma_px};
    double r[4];
    if (!cost(PoseIn(parameters, o->pair), point.data(), r) ||
        r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3] >
            options.bundle.outlier_chi2 * (loop >= 0 || options.bundle.refine_rig ? 25 : 1)) {
      ++*dropped;
      continue;
    }
    seeing.push_back(o);
  }
  return seeing;
}

}  // namespace

void TriangulateTracks(const OptimizeOptions& options, const MissionGraphInput& input,
                       const std::vector<double>& parameters, const std::string& source, TrackPoints* points,
                       MissionGraphResult* result) {
  const auto by_track = TracksById(input, static_cast<int>(input.priors.size()), source);
  const auto loop_of = AcceptedLoopsByPairs(input.loops);
  for (const auto& [key, obs] : by_track) {
    const int64_t id = key.second;
    const int loop = key.first == 1 ? LoopOfPoint(obs, loop_of) : -1;
    if (key.first == 1 && loop < 0) continue;
    Eigen::Vector3d point;
    TrackObservations valid;
    if (!StartPoint(options, input, parameters, obs, &point, &valid)) continue;
    const TrackObservations seeing =
        ObservationsSeeing(options, input, parameters, valid, point, loop, &result->observations_dropped);
    std::set<int> pairs_seeing;
    for (const TrackObservation* o : seeing) pairs_seeing.insert(o->pair);
    if (pairs_seeing.size() < 2) {
      result->observations_dropped += static_cast<int>(seeing.size());
      continue;
    }
    for (int a = 0; a < 3; ++a) points->xyz.push_back(point[a]);
    result->point_tracks.push_back(key.first == 1 ? -1 - id : id);
    points->kept.push_back(seeing);
    points->loop.push_back(loop);
  }
}

void KeepLoopPoints(const BundleOptions& options, TrackPoints* points, MissionGraphResult* result) {
  for (int l : points->loop) {
    if (l >= 0) ++points->loop_points[l];
  }
  std::vector<double>& xyz = points->xyz;
  size_t w = 0;
  for (size_t m = 0; m < points->kept.size(); ++m) {
    if (points->loop[m] >= 0 && !points->InBundle(points->loop[m], options.min_loop_points)) {
      result->observations_dropped += static_cast<int>(points->kept[m].size());
      continue;
    }
    std::copy(&xyz[3 * m], &xyz[3 * m + 3], &xyz[3 * w]);
    points->kept[w] = points->kept[m];
    points->loop[w] = points->loop[m];
    result->point_tracks[w] = result->point_tracks[m];
    ++w;
  }
  xyz.resize(3 * w);
  points->kept.resize(w);
  points->loop.resize(w);
  result->point_tracks.resize(w);
}

}  // namespace seamap::mission
