#include "frontend.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <unordered_map>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"

namespace seamap::odometry {
namespace {

constexpr int kBorderPx = 12;

// Whether a point is at least kBorderPx inside the image (KLT's window fits).
bool InsideBorder(const cv::Point2f& p, const cv::Mat& image) {
  return p.x >= kBorderPx && p.y >= kBorderPx && p.x < image.cols - kBorderPx && p.y < image.rows - kBorderPx;
}

// An ORB or SIFT extractor keeping at most n keypoints.
cv::Ptr<cv::Feature2D> MakeExtractor(const std::string& type, int n) {
  if (type == "orb") return cv::ORB::create(n);
  return cv::SIFT::create(n);
}

// The pairs are rectified already when both cameras share distortion-free
// intrinsics, the right one sits along x without rotation and the
// rectification keeps the intrinsics (OpenCV returns them in single
// precision: compared to a thousandth of a pixel).
bool IsIdentityRectification(const StereoRig& rig, const StereoRectification& r) {
  auto zero = [](const auto& d) {
    return std::all_of(d.begin(), d.end(), [](double v) { return v == 0.0; });
  };
  auto same = [](double a, double b) { return std::abs(a - b) < 1e-3; };
  const PinholeCamera& a = rig.left;
  const PinholeCamera& b = rig.right;
  const bool same_k = a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.width == b.width &&
                      a.height == b.height;
  const Eigen::Vector3d t = rig.right_from_left.translation;
  return same_k && zero(a.distortion) && zero(b.distortion) &&
         RotationAngleBetween(rig.right_from_left.rotation, Eigen::Quaterniond::Identity()) < 1e-12 &&
         std::abs(t.y()) < 1e-12 && std::abs(t.z()) < 1e-12 && same(r.rectified.fx, a.fx) &&
         same(r.rectified.fy, a.fy) && same(r.rectified.cx, a.cx) && same(r.rectified.cy, a.cy);
}

// KLT's starts for the previous frame's features: their positions (`prev`)
// moved by the predicted motion (`this_from_previous`, null: none) where the
// point lands in front of the camera `cam` and inside `image`, else unmoved.
void PredictedStarts(const std::vector<StereoFeature>& features, const Rigid3* this_from_previous,
                     const PinholeCamera& cam, const cv::Mat& image, std::vector<cv::Point2f>* prev,
                     std::vector<cv::Point2f>* next) {
  for (const StereoFeature& f : features) {
    prev->emplace_back(static_cast<float>(f.left.x()), static_cast<float>(f.left.y()));
    cv::Point2f guess = prev->back();
    if (this_from_previous != nullptr) {
      const Eigen::Vector3d x = *this_from_previous * f.point.point;
      if (x.z() > 0.1) {
        const cv::Point2f p(static_cast<float>(cam.fx * x.x() / x.z() + cam.cx),
                            static_cast<float>(cam.fy * x.y() / x.z() + cam.cy));
        if (p.x >= 0 && p.y >= 0 && p.x < image.cols && p.y < image.rows) guess = p;
      }
    }
    next->push_back(guess);
  }
}

// The infinite homography of the rotation of `this_from_previous` for the
// camera `cam`: current pixel = H derotated pixel.
cv::Matx33d DerotationHomography(const PinholeCamera& cam, const Rigid3& this_from_previous) {
  const cv::Matx33d k(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const Eigen::Matrix3d r = this_from_previous.RotationMatrix();
  const cv::Matx33d r_cv(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2));
  return k * r_cv * k.inv();
}

}  // namespace

FrontEnd::FrontEnd(const StereoRig& rig, const FrontEndOptions& options) : rig_(rig), options_(options) {
  rectification_ = ComputeRectification(rig, 0.0);
  identity_rectification_ = IsIdentityRectification(rig, rectification_);
  spdlog::debug("rectified: fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} baseline {:.4f} m, {}x{}{}", rectification_.rectified.fx,
                rectification_.rectified.fy, rectification_.rectified.cx, rectification_.rectified.cy,
                rectification_.baseline_m, rectification_.rectified.width, rectification_.rectified.height,
                identity_rectification_ ? " (the input pairs are rectified already)" : "");
  // Coarse disparities at a quarter of the resolution seed the stereo KLT of
  // new features: 3x3 blocks, the disparity range rounded up to 16.
  const int range = std::max(16, (static_cast<int>(std::ceil(options_.max_disparity_px / 4)) + 15) / 16 * 16);
  coarse_matcher_ = cv::StereoSGBM::create(0, range, 3, 8 * 9, 32 * 9, 1, 31, 10, 0, 0, cv::StereoSGBM::MODE_SGBM);
  if (!identity_rectification_) {
    const cv::Size size(rig.left.width, rig.left.height);
    cv::initUndistortRectifyMap(CameraMatrixCv(rig.left), DistortionCv(rig.left), rectification_.R1,
                                rectification_.P1, size, CV_16SC2, map_left_x_, map_left_y_);
    cv::initUndistortRectifyMap(CameraMatrixCv(rig.right), DistortionCv(rig.right), rectification_.R2,
                                rectification_.P2, size, CV_16SC2, map_right_x_, map_right_y_);
  }
}

Eigen::Vector2d FrontEnd::RawLeft(const Eigen::Vector2d& p) const {
  return identity_rectification_ ? p : RawLeftPixel(rig_, rectification_, p);
}

Eigen::Vector2d FrontEnd::RawRight(const Eigen::Vector2d& p) const {
  return identity_rectification_ ? p : RawRightPixel(rig_, rectification_, p);
}

void FrontEnd::Rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, Frame* frame) const {
  cv::Mat left = left_raw, right = right_raw;
  if (!identity_rectification_) {
    cv::remap(left_raw, left, map_left_x_, map_left_y_, cv::INTER_LINEAR);
    cv::remap(right_raw, right, map_right_x_, map_right_y_, cv::INTER_LINEAR);
  }
  HighPass(left, options_.highpass_sigma_px, &frame->left);
  HighPass(right, options_.highpass_sigma_px, &frame->right);
}

void FrontEnd::DetectNew(const Frame& frame, const std::vector<cv::Point2f>& existing,
                         std::vector<cv::Point2f>* fresh) const {
  const int b = options_.bucket_px;
  const int cols = (frame.left.cols + b - 1) / b, rows = (frame.left.rows + b - 1) / b;
  std::vector<int> count(static_cast<size_t>(cols * rows), 0);
  for (const cv::Point2f& p : existing) {
    const int cx = std::clamp(static_cast<int>(p.x) / b, 0, cols - 1), cy = std::clamp(static_cast<int>(p.y) / b, 0, rows - 1);
    ++count[static_cast<size_t>(cy * cols + cx)];
  }
  std::vector<cv::KeyPoint> corners;
  cv::FAST(frame.left, corners, options_.fast_threshold, true);
  std::sort(corners.begin(), corners.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& c) { return a.response > c.response; });
  int total = static_cast<int>(existing.size());
  for (const cv::KeyPoint& k : corners) {
    if (total >= options_.max_features) break;
    if (!InsideBorder(k.pt, frame.left)) continue;
    int& c = count[static_cast<size_t>(static_cast<int>(k.pt.y) / b * cols + static_cast<int>(k.pt.x) / b)];
    if (c >= options_.per_bucket) continue;
    ++c;
    ++total;
    fresh->push_back(k.pt);
  }
}

void FrontEnd::StereoMatchKlt(Frame* frame, std::vector<cv::Point2f>* left, std::vector<int64_t>* tracks,
                              const std::vector<float>& disparity_guess) {
  frame->features.clear();
  if (left->empty()) return;
  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  constexpr int kStereoLevels = 2;  // the starts below are within a few pixels (the coarse ones within 4)
  // The left pyramid is the one tracking built (its first levels are the same).
  const std::vector<cv::Mat>& left_pyramid = frame->left_pyramid;
  std::vector<cv::Mat> right_pyramid;
  cv::buildOpticalFlowPyramid(frame->right, right_pyramid, window, kStereoLevels);
  // Initial right positions: a tracked feature's previous disparity, else the
  // semi-global matching disparity of the pair at a quarter of the
  // resolution (computed when a new feature needs it); KLT refines them to
  // subpixel. A new feature without a coarse disparity (occluded, or not
  // unique at that scale) gets no stereo match.
  std::vector<cv::Point2f> right(left->size()), back;
  std::vector<uchar> seeded(left->size(), 1);
  cv::Mat coarse;  // CV_16S, 1/16 px at a quarter of the resolution
  for (size_t i = 0; i < left->size(); ++i) {
    const cv::Point2f& l = (*left)[i];
    if (i < disparity_guess.size() && std::isfinite(disparity_guess[i])) {
      right[i] = cv::Point2f(l.x - disparity_guess[i], l.y);
      continue;
    }
    if (coarse.empty()) {
      cv::Mat left_small, right_small;
      cv::resize(frame->left, left_small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
      cv::resize(frame->right, right_small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
      // Padded on the left by the disparity range: semi-global matching
      // leaves the first range columns of its input without disparities.
      const int pad = coarse_matcher_->getNumDisparities();
      cv::copyMakeBorder(left_small, left_small, 0, 0, pad, 0, cv::BORDER_REPLICATE);
      cv::copyMakeBorder(right_small, right_small, 0, 0, pad, 0, cv::BORDER_REPLICATE);
      cv::Mat padded;
      coarse_matcher_->compute(left_small, right_small, padded);
      coarse = padded(cv::Rect(pad, 0, padded.cols - pad, padded.rows));
    }
    const int u = std::clamp(static_cast<int>(l.x / 4), 0, coarse.cols - 1);
    const int v = std::clamp(static_cast<int>(l.y / 4), 0, coarse.rows - 1);
    const int16_t d16 = coarse.at<int16_t>(v, u);
    seeded[i] = d16 >= 0;
    right[i] = cv::Point2f(l.x - (d16 >= 0 ? 4.0f * d16 / 16.0f : 0.0f), l.y);
  }
  std::vector<uchar> status, status_back;
  std::vector<float> error;
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  cv::calcOpticalFlowPyrLK(left_pyramid, right_pyramid, *left, right, status, error, window, kStereoLevels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  back = *left;
  cv::calcOpticalFlowPyrLK(right_pyramid, left_pyramid, right, back, status_back, error, window, kStereoLevels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const PinholeCamera& cam = rectification_.rectified;
  for (size_t i = 0; i < left->size(); ++i) {
    if (!seeded[i] || !status[i] || !status_back[i]) continue;
    const cv::Point2f& l = (*left)[i];
    const cv::Point2f& r = right[i];
    if (cv::norm(back[i] - l) > options_.max_fb_error_px) continue;
    if (std::abs(r.y - l.y) > options_.max_row_error_px) continue;
    const double d = l.x - r.x;
    if (d < options_.min_disparity_px || d > options_.max_disparity_px) continue;
    StereoFeature f;
    f.track = (*tracks)[i];
    f.left = {l.x, l.y};
    f.right_u = r.x;
    f.point = TriangulateRectified(cam, rectification_.baseline_m, f.left, f.right_u - options_.disparity_offset_px,
                                   options_.sigma_px);
    if (!f.point.valid) continue;
    frame->features.push_back(f);
  }
}

void FrontEnd::Process(const cv::Mat& left_raw, const cv::Mat& right_raw, const Frame* previous,
                       const Rigid3* predicted, Frame* frame, std::vector<Match>* matches) {
  SEAMAP_CHECK(left_raw.type() == CV_8UC1 && right_raw.type() == CV_8UC1);
  Rectify(left_raw, right_raw, frame);
  matches->clear();
  if (options_.features != "klt") {
    ProcessDescriptors(previous, frame, matches);
    return;
  }
  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  cv::buildOpticalFlowPyramid(frame->left, frame->left_pyramid, window, options_.klt_levels);
  Track(previous, predicted, frame, matches);
}

void FrontEnd::TrackForwardBackward(const std::vector<cv::Mat>& previous_pyramid, const std::vector<cv::Mat>& into,
                                    const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>* to,
                                    std::vector<uchar>* ok, std::vector<float>* fb) const {
  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
  std::vector<uchar> status, status_back;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_pyramid, into, from, *to, status, error, window, options_.klt_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<cv::Point2f> back = from;
  cv::calcOpticalFlowPyrLK(into, previous_pyramid, *to, back, status_back, error, window, options_.klt_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  ok->resize(from.size());
  fb->resize(from.size());
  for (size_t i = 0; i < from.size(); ++i) {
    (*ok)[i] = status[i] && status_back[i];
    (*fb)[i] = static_cast<float>(cv::norm(back[i] - from[i]));
  }
}

void FrontEnd::RetrackLost(const std::vector<cv::Mat>& previous_pyramid, const std::vector<cv::Mat>& pyramid,
                           const std::vector<cv::Point2f>& prev, std::vector<cv::Point2f>* next,
                           std::vector<uchar>* ok, std::vector<float>* fb) const {
  std::vector<size_t> lost;
  std::vector<cv::Point2f> from, still;
  for (size_t i = 0; i < prev.size(); ++i) {
    if (!(*ok)[i] || (*fb)[i] > options_.max_fb_error_px) {
      lost.push_back(i);
      from.push_back(prev[i]);
    }
  }
  if (lost.empty()) return;
  still = from;
  std::vector<uchar> ok_still;
  std::vector<float> fb_still;
  TrackForwardBackward(previous_pyramid, pyramid, from, &still, &ok_still, &fb_still);
  for (size_t k = 0; k < lost.size(); ++k) {
    const size_t i = lost[k];
    if (ok_still[k] && (!(*ok)[i] || fb_still[k] < (*fb)[i])) {
      (*next)[i] = still[k];
      (*ok)[i] = 1;
      (*fb)[i] = fb_still[k];
    }
  }
}

FrontEnd::TrackedFeatures FrontEnd::TrackPrevious(const Frame& previous, const Rigid3* predicted,
                                                  const Frame& frame) const {
  TrackedFeatures out;
  std::vector<cv::Point2f> prev, next;
  const PinholeCamera& cam = rectification_.rectified;
  const Rigid3 this_from_previous = predicted != nullptr ? predicted->Inverse() : Rigid3::Identity();
  PredictedStarts(previous.features, predicted != nullptr ? &this_from_previous : nullptr, cam, frame.left, &prev,
                  &next);
  // A large predicted rotation turns the patches beyond what KLT's
  // translation window follows: the features are then tracked into the
  // current image warped back by that rotation (its infinite homography H:
  // current pixel = H derotated pixel), where they keep their orientation,
  // and the tracked positions are mapped forward again.
  const std::vector<cv::Mat>* target = &frame.left_pyramid;
  std::vector<cv::Mat> derotated_pyramid;
  cv::Matx33d h = cv::Matx33d::eye();
  out.derotated = predicted != nullptr && RotationAngleBetween(predicted->rotation, Eigen::Quaterniond::Identity()) >
                                              options_.derotate_above_rad;
  if (out.derotated) {
    h = DerotationHomography(cam, this_from_previous);
    cv::Mat derotated;
    cv::warpPerspective(frame.left, derotated, h, frame.left.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                        cv::BORDER_CONSTANT, cv::Scalar(128));
    const cv::Size window(options_.klt_window_px, options_.klt_window_px);
    cv::buildOpticalFlowPyramid(derotated, derotated_pyramid, window, options_.klt_levels);
    target = &derotated_pyramid;
    cv::perspectiveTransform(next, next, h.inv());
  }
  // Track from the predicted positions and, when a prediction was made, also
  // from zero motion (a bad prediction must not drag every track with it).
  std::vector<uchar> ok;
  std::vector<float> fb;
  TrackForwardBackward(previous.left_pyramid, *target, prev, &next, &ok, &fb);
  if (out.derotated) cv::perspectiveTransform(next, next, h);
  if (predicted != nullptr) RetrackLost(previous.left_pyramid, frame.left_pyramid, prev, &next, &ok, &fb);
  for (size_t i = 0; i < prev.size(); ++i) {
    const cv::Point2f& p = next[i];
    if (!ok[i] || fb[i] > options_.max_fb_error_px) continue;
    if (!InsideBorder(p, frame.left)) continue;
    out.points.push_back(p);
    out.tracks.push_back(previous.features[i].track);
    out.from_index.push_back(static_cast<int>(i));
    const StereoFeature& f = previous.features[i];
    out.guesses.push_back(static_cast<float>(f.left.x() - f.right_u));
  }
  return out;
}

void FrontEnd::Track(const Frame* previous, const Rigid3* predicted, Frame* frame, std::vector<Match>* matches) {
  matches->clear();
  TrackedFeatures tracked;
  if (previous != nullptr && !previous->features.empty()) tracked = TrackPrevious(*previous, predicted, *frame);
  const size_t kept = tracked.points.size();
  std::vector<cv::Point2f> fresh;
  DetectNew(*frame, tracked.points, &fresh);
  frame->detected = static_cast<int>(kept + fresh.size());
  for (const cv::Point2f& p : fresh) {
    tracked.points.push_back(p);
    tracked.tracks.push_back(next_track_++);
  }
  StereoMatchKlt(frame, &tracked.points, &tracked.tracks, tracked.guesses);
  spdlog::debug("front end{}: {} tracked of {}, {} new, {} with a stereo match", tracked.derotated ? " (derotated)" : "",
                kept, previous != nullptr ? previous->features.size() : 0, fresh.size(), frame->features.size());
  // Matches: tracked features that kept a stereo match here.
  std::unordered_map<int64_t, int> previous_of_track;
  for (size_t i = 0; i < kept; ++i) previous_of_track[tracked.tracks[i]] = tracked.from_index[i];
  for (size_t j = 0; j < frame->features.size(); ++j) {
    const auto it = previous_of_track.find(frame->features[j].track);
    if (it != previous_of_track.end()) matches->push_back({it->second, static_cast<int>(j)});
  }
}

void FrontEnd::ProcessDescriptors(const Frame* previous, Frame* frame, std::vector<Match>* matches) {
  DescribeStereo(options_.features, frame);
  if (previous != nullptr) MatchDescriptors(options_.features, *previous, frame, 0.25 * frame->left.cols, matches);
}

void FrontEnd::Rescue(const Frame& previous, const Frame& current, Frame* previous_described,
                      Frame* current_described, std::vector<Match>* matches) {
  matches->clear();
  // Left keypoints and descriptors of both frames (in parallel); their right
  // columns by the stereo KLT, which is subpixel where descriptors are not.
  auto detect = [this](const Frame* frame, std::vector<cv::KeyPoint>* keys, cv::Mat* descriptors) {
    MakeExtractor(options_.rescue_features, options_.max_features)
        ->detectAndCompute(frame->left, cv::noArray(), *keys, *descriptors);
  };
  std::vector<cv::KeyPoint> keys[2];
  cv::Mat descriptors[2];
  std::future<void> other = std::async(std::launch::async, detect, &previous, &keys[0], &descriptors[0]);
  detect(&current, &keys[1], &descriptors[1]);
  other.get();
  *previous_described = previous;
  *current_described = current;
  Frame* frames[2] = {previous_described, current_described};
  for (int k = 0; k < 2; ++k) {
    Frame* frame = frames[k];
    std::vector<cv::Point2f> points;
    std::vector<int64_t> tracks;
    std::unordered_map<int64_t, int> row_of;  // track -> descriptor row
    for (size_t j = 0; j < keys[k].size(); ++j) {
      const cv::Point2f& p = keys[k][j].pt;
      if (!InsideBorder(p, frame->left)) continue;
      points.push_back(p);
      tracks.push_back(next_track_);
      row_of[next_track_++] = static_cast<int>(j);
    }
    StereoMatchKlt(frame, &points, &tracks, {});
    frame->descriptors = cv::Mat(static_cast<int>(frame->features.size()), descriptors[k].cols, descriptors[k].type());
    for (size_t j = 0; j < frame->features.size(); ++j) {
      descriptors[k].row(row_of[frame->features[j].track]).copyTo(frame->descriptors.row(static_cast<int>(j)));
    }
  }
  // A turn moves the image's corners by a large fraction of its width.
  MatchDescriptors(options_.rescue_features, *previous_described, current_described, 0.5 * current.left.cols, matches);
}

void FrontEnd::DescribeStereo(const std::string& type, Frame* frame) {
  const cv::Ptr<cv::Feature2D> extractor = MakeExtractor(type, options_.max_features * 2);
  std::vector<cv::KeyPoint> kl, kr;
  cv::Mat dl, dr;
  extractor->detectAndCompute(frame->left, cv::noArray(), kl, dl);
  extractor->detectAndCompute(frame->right, cv::noArray(), kr, dr);
  frame->detected = static_cast<int>(kl.size());
  const int norm = type == "orb" ? cv::NORM_HAMMING : cv::NORM_L2;
  // Stereo: for each left keypoint, the best right one on the same row within the disparity range.
  std::vector<std::vector<int>> by_row(static_cast<size_t>(frame->right.rows + 1));
  for (size_t j = 0; j < kr.size(); ++j) by_row[std::clamp(static_cast<int>(std::lround(kr[j].pt.y)), 0, frame->right.rows)].push_back(static_cast<int>(j));
  frame->features.clear();
  frame->descriptors.release();
  std::vector<int> rows;
  const int reach = static_cast<int>(std::ceil(options_.max_row_error_px));
  for (size_t i = 0; i < kl.size(); ++i) {
    const cv::Point2f& l = kl[i].pt;
    double best = 1e300, second = 1e300;
    int best_j = -1;
    const int row = static_cast<int>(std::lround(l.y));
    for (int rr = std::max(0, row - reach); rr <= std::min(frame->right.rows, row + reach); ++rr) {
      for (int j : by_row[static_cast<size_t>(rr)]) {
        const double d = l.x - kr[j].pt.x;
        if (d < options_.min_disparity_px || d > options_.max_disparity_px) continue;
        if (std::abs(kr[j].pt.y - l.y) > options_.max_row_error_px) continue;
        const double dist = cv::norm(dl.row(static_cast<int>(i)), dr.row(j), norm);
        if (dist < best) {
          second = best;
          best = dist;
          best_j = j;
        } else if (dist < second) {
          second = dist;
        }
      }
    }
    if (best_j < 0 || best > 0.8 * second) continue;
    StereoFeature f;
    f.left = {l.x, l.y};
    f.right_u = kr[best_j].pt.x;
    f.point = TriangulateRectified(rectification_.rectified, rectification_.baseline_m, f.left,
                                   f.right_u - options_.disparity_offset_px,
                                   options_.sigma_px);
    if (!f.point.valid) continue;
    f.track = next_track_++;
    frame->features.push_back(f);
    rows.push_back(static_cast<int>(i));
  }
  frame->descriptors = cv::Mat(static_cast<int>(rows.size()), dl.cols, dl.type());
  for (size_t k = 0; k < rows.size(); ++k) dl.row(rows[k]).copyTo(frame->descriptors.row(static_cast<int>(k)));
}

void FrontEnd::MatchDescriptors(const std::string& type, const Frame& previous, Frame* frame, double max_shift_px,
                                std::vector<Match>* matches) {
  if (previous.features.empty() || frame->features.empty()) return;
  // Mutual best matches of the left descriptors.
  cv::BFMatcher matcher(type == "orb" ? cv::NORM_HAMMING : cv::NORM_L2, /*crossCheck=*/true);
  std::vector<cv::DMatch> found;
  matcher.match(previous.descriptors, frame->descriptors, found);
  for (const cv::DMatch& m : found) {
    const Eigen::Vector2d shift = frame->features[m.trainIdx].left - previous.features[m.queryIdx].left;
    if (shift.norm() > max_shift_px) continue;
    frame->features[m.trainIdx].track = previous.features[m.queryIdx].track;
    matches->push_back({m.queryIdx, m.trainIdx});
  }
}

}  // namespace seamap::odometry
