// Sliding-window bundle adjustment of the stereo odometry: the last few
// pairs' poses, the points of the feature tracks they share and the stereo
// pair's disparity offset, refined together on the stereo reprojection error.
// A point seen over several pairs ties their motions together, and its depth
// changing along the window is what makes the disparity offset observable.
#pragma once

#include <deque>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamap/camera/stereo_motion.h"
#include "seamap/geometry/rigid3.h"
#include "seamap/odometry/odometry.h"

namespace seamap::odometry {

// One stereo observation of a track segment: the rectified (u_left, v) and
// the right column as measured (the offset not applied).
struct WindowObservation {
  int64_t segment = 0;
  int frame = 0;  // a pair in the window
  Eigen::Vector3d pixels = Eigen::Vector3d::Zero();
};

class SlidingWindow {
 public:
  SlidingWindow(const RectifiedCamera& camera, const WindowOptions& options);

  // Starts a new window (after a failed edge: its frames are not connected).
  void Reset();
  // Appends pair `frame` with its pose guess (world_from_camera, rectified
  // left frame of an arbitrary window-local world) and observations in it
  // or in earlier pairs of the window; the oldest pair leaves when the
  // window is full.
  void Add(int frame, const Rigid3& world_from_camera, const std::vector<WindowObservation>& observations);
  // Refines the window; the oldest pose stays fixed. `offset_px`: the
  // disparity offset, in: the prior's mean, out: the estimate (or the fixed
  // value); `offset_variance` (optional): its variance. False when there is
  // nothing to refine (fewer than two pairs) or the solve failed.
  bool Optimize(double* offset_px, double* offset_variance = nullptr);

  // The pairs in the window, oldest first, and their poses.
  std::vector<int> Frames() const;
  Rigid3 Pose(int frame) const;

 private:
  struct Pose7 {
    int frame = 0;
    double q[4] = {1, 0, 0, 0};
    double t[3] = {0, 0, 0};
    Rigid3 AsRigid() const;
  };
  struct Segment {
    std::vector<std::pair<int, Eigen::Vector3d>> observations;  // (frame, pixels)
    Eigen::Vector3d world = Eigen::Vector3d::Zero();
    bool has_world = false;
  };

  RectifiedCamera camera_;
  WindowOptions options_;
  std::deque<Pose7> poses_;
  std::map<int64_t, Segment> segments_;
};

}  // namespace seamap::odometry
