// The stereo front end: rectify a pair, keep features spread over the image
// (bucketing), match them left-right along the epipolar row within the
// disparity range, triangulate with first-order covariance, and associate
// them with the previous pair (KLT tracking, or ORB/SIFT descriptor matching).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "seamap/camera/highpass.h"
#include "seamap/camera/stereo_rig.h"
#include "seamap/camera/triangulation.h"
#include "seamap/odometry/odometry.h"

namespace seamap::odometry {

struct StereoFeature {
  int64_t track = 0;
  Eigen::Vector2d left = Eigen::Vector2d::Zero();  // rectified pixels
  double right_u = 0.0;                            // as measured (the disparity offset not applied)
  TriangulatedPoint point;                         // rectified left frame
};

struct Frame {
  cv::Mat left, right;                 // rectified grey images
  std::vector<cv::Mat> left_pyramid;   // for KLT
  std::vector<StereoFeature> features;
  cv::Mat descriptors;                 // orb/sift: one row per feature
  int detected = 0;                    // corners detected before stereo matching
};

// Feature `from` of the previous frame is feature `to` of this one.
struct Match {
  int from = 0, to = 0;
};

class FrontEnd {
 public:
  FrontEnd(const StereoRig& rig, const FrontEndOptions& options);
  // Rectifies a raw pair (grey 8-bit) into `frame` and finds its stereo
  // features; when `previous` is given, tracks or matches them into this
  // frame first (continuing their track ids) and lists the matches.
  // `predicted` (optional): the expected motion, this frame's rectified left
  // camera in the previous one's (x_previous = T x_this), which seeds KLT.
  void Process(const cv::Mat& left_raw, const cv::Mat& right_raw, const Frame* previous, const Rigid3* predicted,
               Frame* frame, std::vector<Match>* matches);

  // klt: tracks the previous frame's features into `frame` (rectified, its
  // pyramid built) again with another prediction, then tops up and
  // stereo-matches as Process does.
  void Track(const Frame* previous, const Rigid3* predicted, Frame* frame, std::vector<Match>* matches);
  // When tracking lost a pair: both frames matched from scratch with the
  // rescue descriptors, as copies with those features (new track ids), for a
  // coarse motion that Track then starts from.
  void Rescue(const Frame& previous, const Frame& current, Frame* previous_described, Frame* current_described,
              std::vector<Match>* matches);

  const StereoRectification& rectification() const { return rectification_; }
  // The disparity offset added to measured disparities from now on (px).
  void SetDisparityOffset(double offset_px) { options_.disparity_offset_px = offset_px; }
  // Raw (distorted) pixel of a rectified left or right pixel.
  Eigen::Vector2d RawLeft(const Eigen::Vector2d& rectified) const;
  Eigen::Vector2d RawRight(const Eigen::Vector2d& rectified) const;

 private:
  // The previous frame's features that KLT tracked into this frame.
  struct TrackedFeatures {
    std::vector<cv::Point2f> points;  // in this frame's left image
    std::vector<int64_t> tracks;
    std::vector<int> from_index;  // the feature in the previous frame
    std::vector<float> guesses;   // its disparity in the previous pair
    bool derotated = false;       // tracked into the image with the predicted rotation taken out
  };

  void Rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, Frame* frame) const;
  // klt: the features of `previous` tracked into `frame` (its pyramid built)
  // from their predicted positions (`predicted` optional, as in Process) and
  // kept where forward-backward consistent and inside the border.
  TrackedFeatures TrackPrevious(const Frame& previous, const Rigid3* predicted, const Frame& frame) const;
  // KLT of `from` (pixels of `previous_pyramid`) into `into` from the starts in
  // `to`, and back: per point whether both ways succeeded (`ok`) and the
  // forward-backward error (`fb`, px).
  void TrackForwardBackward(const std::vector<cv::Mat>& previous_pyramid, const std::vector<cv::Mat>& into,
                            const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>* to,
                            std::vector<uchar>* ok, std::vector<float>* fb) const;
  // The features of `prev` the prediction lost (`next`, `ok`, `fb` as
  // TrackForwardBackward gave them) tracked again from zero motion; per
  // feature the forward-backward consistent result wins.
  void RetrackLost(const std::vector<cv::Mat>& previous_pyramid, const std::vector<cv::Mat>& pyramid,
                   const std::vector<cv::Point2f>& prev, std::vector<cv::Point2f>* next, std::vector<uchar>* ok,
                   std::vector<float>* fb) const;
  // `disparity_guess`: per point, its disparity in the previous pair (NaN: search the row).
  void StereoMatchKlt(Frame* frame, std::vector<cv::Point2f>* left, std::vector<int64_t>* tracks,
                      const std::vector<float>& disparity_guess);
  void DetectNew(const Frame& frame, const std::vector<cv::Point2f>& existing, std::vector<cv::Point2f>* fresh) const;
  void ProcessDescriptors(const Frame* previous, Frame* frame, std::vector<Match>* matches);
  // `type` (orb | sift) keypoints of the left and right images matched along
  // the rows within the disparity range and triangulated, as the frame's
  // features (new track ids) with their left descriptors.
  void DescribeStereo(const std::string& type, Frame* frame);
  // Mutual best descriptor matches from `previous` into `frame` that moved at
  // most `max_shift_px` (the matched features continue their tracks).
  void MatchDescriptors(const std::string& type, const Frame& previous, Frame* frame, double max_shift_px,
                        std::vector<Match>* matches);

  StereoRig rig_;
  FrontEndOptions options_;
  StereoRectification rectification_;
  bool identity_rectification_ = false;
  cv::Mat map_left_x_, map_left_y_, map_right_x_, map_right_y_;
  cv::Ptr<cv::StereoSGBM> coarse_matcher_;
  int64_t next_track_ = 0;
};

}  // namespace seamap::odometry
