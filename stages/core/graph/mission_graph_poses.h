// Internal to the mission graph: the pose blocks of its parameter buffer
// (one buffer holds the poses, the compass bias, the rig and the points) and
// where the optimisation starts from.
#pragma once

#include <cstddef>
#include <vector>

#include "seamap/geometry/rigid3.h"
#include "seamap/graph/mission_graph.h"

namespace seamap::mission {

// Where the points start in the parameter buffer of n poses: after the
// poses (7 each), the compass bias (1) and the rig's right-from-left (q, t).
size_t FirstPoint(int n);

// Pose block k ([qx qy qz qw tx ty tz]) of a parameter buffer.
const double* PoseIn(const std::vector<double>& parameters, int k);

// Pose block [qx qy qz qw tx ty tz] as a pose.
Rigid3 LoadPose(const double* p);

// Every parameter in one buffer: the poses, the compass bias, the rig's
// right-from-left (q, t), then (MissionGraph) the points. Ceres' covariance
// orders the blocks by their addresses, so one buffer in a fixed order keeps
// the covariances bit-identical from run to run. The start poses: `initial`,
// else the navigation priors, else the odometry-only trajectory (else the
// identity); the bias starts at 0.
std::vector<double> StartParameters(const MissionGraphInput& input, const std::vector<Rigid3>& initial, int n,
                                    bool navigation);

}  // namespace seamap::mission
