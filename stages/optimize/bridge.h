// The pairs that ingest skipped for a bad image, bridged in the trajectory
// product by the navigation: a row at each one's time, flagged `bridged`.
#pragma once

#include <vector>

#include "seamap/formats/image_list.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geo/geodesy.h"
#include "seamap/optimize/optimize.h"

namespace seamap {

// Sets `row`'s geodetic columns from its vehicle position with a `frame`
// (may be null: nothing set).
void SetGeodetic(const LocalNedFrame* frame, TrajectoryRow* row);

// `rows` (the optimised pairs, in time order, with vehicle poses) with a row
// for each of `skipped` merged in by time. A bridged pose is the
// navigation's at its time (`navigation`: the solution at the sensor rate)
// corrected as its neighbours were (the optimised pose times the inverse of
// the navigation's, interpolated between them); its variances are theirs,
// interpolated, plus what dead reckoning adds between them (a Brownian
// bridge of the graph's dead-reckoning increments). The camera is at the
// rig's mount `vehicle_from_camera`; geodetic columns with a `frame`.
// Without vehicle poses or navigation nothing is bridged.
std::vector<TrajectoryRow> WithBridgedPairs(const std::vector<TrajectoryRow>& rows,
                                            const std::vector<PosePrior>& navigation,
                                            const std::vector<SkippedPair>& skipped, const OptimizeOptions& options,
                                            const Rigid3& vehicle_from_camera, const LocalNedFrame* frame);

}  // namespace seamap
