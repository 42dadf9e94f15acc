// Internal to the odometry stage: one run of it (OdometryRun) and what it
// reads, shared by odometry.cc (the inputs read, the pairs tracked, each edge
// estimated) and odometry_output.cc (the edges in the camera frames, the
// odometry-only trajectory, the summary and the files written).
#pragma once

#include <cstddef>
#include <cstdint>
#include <future>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "frontend.h"
#include "multicam.h"
#include "spbm.h"
#include "window.h"
#include "seamap/camera/stereo_motion.h"
#include "seamap/core/timer.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/odometry/odometry.h"

namespace seamap::odometry {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// A pair's decoded images (and the ring's) and the seconds they took.
struct Pair {
  cv::Mat left, right;
  std::vector<cv::Mat> ring;  // the camera ring's images (multicam)
  double decode_s = 0;
};

// Ingest's outputs the stage reads.
struct OdometryInput {
  IngestFiles ingest;
  std::vector<ImagePair> pairs;
  RigFile rig;
  std::vector<PosePrior> priors;  // one per pair
  MissionInfo info;
};

// The camera ring (multicam): its cameras and one row of ring images per pair.
struct CameraRing {
  std::vector<RingCamera> cameras;
  std::vector<RingFrame> frames;
};

// The feature tracks seen in two pairs or more, and the count of all tracks.
struct FeatureTracks {
  size_t num_tracks = 0;
  std::vector<TrackObservation> kept;
};

// One run of the stage: the pairs tracked in order, each edge's two-pair
// motion (matched again when weak; the camera ring's with multicam) refined
// in the sliding window, then the odometry-only trajectory, the feature
// tracks and the manifest written.
class OdometryRun {
 public:
  // Reads ingest's outputs (throws as ReadOdometryInput and ReadCameraRing do).
  OdometryRun(const OdometryOptions& options, const Workspace& workspace);
  OdometrySummary Run();

 private:
  // The window's adjustment after pair i runs while pair i+1 is tracked
  // (its offset reaches the front end one pair later); the result is applied
  // before pair i+1 joins the window.
  struct Adjusted {
    bool ok = false;
    double offset = 0, variance = 0, seconds = 0;
  };

  std::vector<std::string> RingImages(size_t i) const;
  Rigid3 Mount(size_t i) const;
  void Observe(const odometry::StereoFeature& f, size_t i);
  bool Navigated(size_t i) const;
  Rigid3 PriorMotion(size_t i) const;
  Matrix6d PriorCovariance(const Rigid3& prior) const;
  bool ConsistentWithNavigation(const MotionEstimate& m, size_t i, OdometryEdge* e) const;
  void RestartWindow(size_t i);
  void ApplyWindow();
  void StartWindowAdjustment(size_t i);
  MotionEstimate Estimate(const odometry::Frame& from, const odometry::Frame& to,
                          const std::vector<odometry::Match>& found, size_t i);

  void TrackPairs();
  void TrackFeatures(size_t i, const Pair& images);
  void EstimateEdge(size_t i, const Pair& images);
  double RescueWeakEdge(size_t i, MotionEstimate* m);
  void RingMotion(size_t i, const std::vector<cv::Mat>& images, MotionEstimate* m);
  OdometryEdge NewEdge(size_t i, const MotionEstimate& m) const;
  void ContinueWindowSegments(size_t i, const MotionEstimate& m);
  void EdgesToCameraFrames();
  std::vector<TrajectoryRow> Trajectory() const;
  void SetVehicle(size_t i, const Rigid3& world_from_camera, const Matrix6d& sigma, const LocalNedFrame* frame,
                  TrajectoryRow* r) const;
  void SummariseEdges();
  void WriteOutputs(const std::vector<TrajectoryRow>& rows, const FeatureTracks& tracks);
  void LogSummary() const;

  const OdometryOptions& options_;
  const Workspace& workspace_;
  const Timer timer_;  // the stage's wall time, from reading the inputs on
  const OdometryInput input_;
  odometry::FrontEnd front_;
  const RectifiedCamera camera_;
  const bool multicam_;  // the stereo pair's two-pair estimate gives the ring's scale
  const bool windowed_;  // the sliding window estimates the disparity offset; the two-pair estimates take the window's
  MotionOptions motion_options_;
  const CameraRing ring_;  // multicam only
  odometry::MultiCameraVo ring_vo_;
  const Eigen::Matrix3d rect_from_left_;
  const Rigid3 s_rect_;
  const std::string method_;
  std::mt19937 rng_;
  double offset_mean_, offset_info_ = 0.0, offset_sum_ = 0.0;
  const odometry::WindowOptions window_options_;
  odometry::SlidingWindow window_;
  odometry::Spbm spbm_;
  std::vector<Rigid3> window_pose_;  // rectified left camera in the window's world
  std::unordered_map<int64_t, int64_t> segment_of_;  // front-end track of the previous pair -> window segment
  int64_t next_segment_ = 0;

  OdometrySummary summary_;
  // Edges in the rectified left frames while the pairs are tracked.
  std::vector<OdometryEdge> edges_;
  std::vector<TrackObservation> observations_;
  odometry::Frame previous_, current_;
  std::vector<odometry::Match> matches_;
  std::vector<Correspondence> correspondences_;  // of the latest two-pair estimate
  std::future<Adjusted> adjusting_;  // declared last: waited for before the window goes
};

}  // namespace seamap::odometry
