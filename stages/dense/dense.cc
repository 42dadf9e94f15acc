#include "seamap/dense/dense.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_types.h>
#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/camera/stereo_rig.h"
#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/parallel.h"
#include "seamap/core/progress.h"
#include "seamap/core/stage.h"
#include "seamap/core/timer.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/manifest.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geometry/thinning.h"

namespace seamap {

namespace {

bool CheckRanges(const DenseOptions& o, std::string* why) {
  if (o.max_range_m > o.min_range_m) return true;
  *why = "max_range_m: expected > min_range_m (" + FormatOptionNumber(o.min_range_m, false) + "), found " +
         FormatOptionNumber(o.max_range_m, false);
  return false;
}

}  // namespace

const OptionTable& DenseOptions::Table() {
  static const OptionTable table =
      OptionTable(
          "dense", "dense stereo of every pair (after optimize)",
          {
              {"min_range_m", &DenseOptions::min_range_m, "m", Range::Above(0), 0.3,
               "points nearer the left camera are dropped"},
              {"max_range_m", &DenseOptions::max_range_m, "m", Range::Above(0), 30.0,
               "points farther from the left camera are dropped; above min_range_m"},
              {"disparity_sigma_floor_px", &DenseOptions::disparity_sigma_floor_px, "px", Range::Above(0), 0.05,
               "added in quadrature to the subpixel refinement's disparity 1-sigma (its window's residual over its "
               "gradient energy)"},
              {"disparity_sigma_px", &DenseOptions::disparity_sigma_px, "px", Range::Above(0), 0.25,
               "disparity 1-sigma without subpixel refinement"},
              {"border_px", &DenseOptions::border_px, "px", Range::AtLeast(0), 4,
               "rectified image margin without points"},
              {"voxel_gsd", &DenseOptions::voxel_gsd, "", Range::AtLeast(0), 2.0,
               "PCL thinning: one point per voxel of this many ground sampling distances of the pair (median range / "
               "focal "
               "length; 0: off, every matched pixel)"},
              {"outlier_neighbours", &DenseOptions::outlier_neighbours, "", Range::AtLeast(2).OrZero("off"), 0,
               "PCL statistical outlier removal: neighbours (small survey: 8 costs 3x the time for 2 % lower DEM RMS)"},
              {"outlier_sigma", &DenseOptions::outlier_sigma, "", Range::Above(0), 3.0,
               "statistical outlier removal: a point whose mean neighbour distance exceeds the cloud's mean by this "
               "many "
               "standard deviations is removed"},
              {"chunk_pairs", &DenseOptions::chunk_pairs, "", Range::AtLeast(1), 50,
               "pairs per chunk: one cloud file and one workflow job each"},
              {"threads", &DenseOptions::threads, "", Range::AtLeast(0), 0, "pairs matched in parallel (0: all cores)"},
          })
          .Include("", &DenseOptions::disparity, DisparityOptions::Table())
          .CrossCheck(CheckRanges);
  return table;
}

DenseOptions::DenseOptions() { Table().SetDefaults(this); }
bool DenseOptions::Check(std::string* why) const { return Table().Check(*this, why); }

int DenseChunkCount(int pairs, const DenseOptions& options) {
  const int own = pairs <= 0 ? 0 : (pairs + options.chunk_pairs - 1) / options.chunk_pairs;
  return std::max(own, options.planned_chunks);
}

std::pair<int, int> DenseChunkPairs(int pairs, const DenseOptions& options, int chunk) {
  const int chunks = DenseChunkCount(pairs, options);
  if (chunks == (pairs + options.chunk_pairs - 1) / options.chunk_pairs) {
    const int first = chunk * options.chunk_pairs;
    return {first, std::min(pairs, first + options.chunk_pairs)};
  }
  const auto at = [&](int k) { return static_cast<int>(static_cast<int64_t>(k) * pairs / chunks); };
  return {at(chunk), at(chunk + 1)};
}

namespace {

struct DenseInputs {
  MissionInfo info;
  RigFile rig;
  std::vector<ImagePair> pairs;
  std::vector<PosePrior> poses;
  StereoRectification rect;
  RectificationMaps maps;
  std::unique_ptr<LocalNedFrame> frame;  // georeferenced surveys
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

DenseInputs LoadInputs(const Workspace& workspace) {
  const IngestFiles ingest = workspace.Ingest();
  const OptimizeFiles optimize = workspace.Optimize();
  DenseInputs in;
  in.info = ReadMissionInfo(ingest.MissionInfo().string());
  if (!fs::exists(optimize.Poses())) throw IoError(optimize.Poses().string(), "missing: run seamap optimize first");
  in.rig = ReadRigFile(optimize.Rig().string());
  in.pairs = ReadImageList(ingest.Images().string());
  in.poses = ReadPosePriors(optimize.Poses().string());
  if (in.poses.size() != in.pairs.size()) {
    throw InputError(
        optimize.Poses().string(), 0,
        fmt::format("{} poses for the {} pairs of {}", in.poses.size(), in.pairs.size(), ingest.Images().string()));
  }
  in.rect = ComputeRectification(in.rig.stereo);
  in.maps = ComputeRectificationMaps(in.rig.stereo, in.rect);
  if (in.info.georeferenced) {
    in.frame = std::make_unique<LocalNedFrame>(in.info.origin);
    const Eigen::Vector2d en = GeodeticToUtm(in.info.origin.latitude_deg, in.info.origin.longitude_deg, in.info.utm);
    in.offset = Eigen::Vector3d(std::floor(en.x() / 1000) * 1000, std::floor(en.y() / 1000) * 1000, 0.0);
  }
  return in;
}

struct PairResult {
  DenseCloud cloud;
  nlohmann::json stats;
  long valid = 0, pixels = 0;
};

// One pair: rectify, match, triangulate, sigma, thin and clean.
PairResult DensePair(const DenseOptions& o, const DenseInputs& in, int k) {
  const ImagePair& pair = in.pairs[k];
  const cv::Mat l = cv::imread(pair.left, cv::IMREAD_COLOR), r = cv::imread(pair.right, cv::IMREAD_COLOR);
  if (l.empty()) throw IoError(pair.left, "cannot read the image");
  if (r.empty()) throw IoError(pair.right, "cannot read the image");
  if (l.cols != in.rig.stereo.left.width || l.rows != in.rig.stereo.left.height) {
    throw InputError(pair.left, 0, fmt::format("{}x{} image, the rig is calibrated for {}x{}", l.cols, l.rows,
                                               in.rig.stereo.left.width, in.rig.stereo.left.height));
  }
  cv::Mat lr, rr, lg, rg;
  RectifyPair(in.maps, l, r, &lr, &rr);
  cv::cvtColor(lr, lg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(rr, rg, cv::COLOR_BGR2GRAY);
  DisparityConfidence confidence;
  const cv::Mat disparity = ComputeDisparity(lg, rg, o.disparity, &confidence);
  const cv::Mat& disparity_sigma = confidence.sigma_px;

  const PinholeCamera& cam = in.rect.rectified;
  const double fb = cam.fx * in.rect.baseline_m;
  const Rigid3 world_from_left = in.poses[k].WorldFromVehicle() * pair.VehicleFromCamera(in.rig.vehicle_from_camera);
  const Rigid3 vehicle_from_left = pair.VehicleFromCamera(in.rig.vehicle_from_camera);
  // Height sensitivity to the pose state (north, east, depth, roll, pitch,
  // heading): d up / d depth = -1; the angles by central differences of R.
  Eigen::Matrix3d d_rotation[3];
  for (int a = 0; a < 3; ++a) {
    PosePrior plus = in.poses[k], minus = in.poses[k];
    const double h = 1e-6;
    plus.rpy_rad[a] += h;
    minus.rpy_rad[a] -= h;
    d_rotation[a] = (plus.WorldFromVehicle().RotationMatrix() - minus.WorldFromVehicle().RotationMatrix()) / (2 * h);
  }
  const Matrix6d& cov = in.poses[k].covariance;

  struct Raw {
    Eigen::Vector3d ned;
    float sigma_disparity, sigma_pose;
    cv::Vec3b bgr;
  };
  std::vector<Raw> raw;
  raw.reserve(static_cast<size_t>(disparity.total()) / 2);
  std::vector<float> ranges;
  ranges.reserve(raw.capacity());
  // Per pixel: p_world = A p_rect + t; its height's pose sensitivities are
  // linear in p_rect too (precomputed rows).
  const Eigen::Matrix3d left_from_rect = in.rect.rect_left_from_left.RotationMatrix().transpose();
  const Eigen::Matrix3d world_a = world_from_left.RotationMatrix() * left_from_rect;
  const Eigen::Vector3d world_t = world_from_left.translation;
  const Eigen::Matrix3d vehicle_a = vehicle_from_left.RotationMatrix() * left_from_rect;
  Eigen::Matrix<double, 3, 3> angle_rows;  // row a: d up / d angle_a = row . p_rect + angle_offsets[a]
  Eigen::Vector3d angle_offsets;
  for (int a = 0; a < 3; ++a) {
    angle_rows.row(a) = -(d_rotation[a].row(2) * vehicle_a);
    angle_offsets[a] = -d_rotation[a].row(2).dot(vehicle_from_left.translation);
  }
  const int b = o.border_px;
  for (int v = b; v < disparity.rows - b; ++v) {
    const float* dr = disparity.ptr<float>(v);
    const float* sr = disparity_sigma.ptr<float>(v);
    const cv::Vec3b* colour = lr.ptr<cv::Vec3b>(v);
    for (int u = b; u < disparity.cols - b; ++u) {
      const float d = dr[u];
      if (!(d > 0)) continue;
      const double z = fb / d;
      if (z < o.min_range_m || z > o.max_range_m) continue;
      const Eigen::Vector3d p_rect((u - cam.cx) * z / cam.fx, (v - cam.cy) * z / cam.fy, z);
      const Eigen::Vector3d offset = world_a * p_rect;
      const double sigma_d = std::isnan(sr[u]) ? o.disparity_sigma_px : std::hypot(sr[u], o.disparity_sigma_floor_px);
      // d p / d disparity = -p / d (every coordinate scales with range).
      const double s_disp = std::abs(offset.z()) / d * sigma_d;
      Eigen::Matrix<double, 6, 1> g;
      g << 0, 0, -1, angle_rows * p_rect + angle_offsets;
      const double s_pose = std::sqrt(std::max(0.0, g.dot(cov * g)));
      raw.push_back({offset + world_t, static_cast<float>(s_disp), static_cast<float>(s_pose), colour[u]});
      ranges.push_back(static_cast<float>(p_rect.norm()));
    }
  }
  PairResult result;
  result.pixels = static_cast<long>(disparity.total());
  result.valid = static_cast<long>(raw.size());
  result.cloud.offset_m = in.offset;
  double median_range = 0;
  if (!ranges.empty()) {
    std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
    median_range = ranges[ranges.size() / 2];
  }
  const double gsd = median_range / cam.fx;

  // Local NED -> UTM is affine to well below a micrometre over a footprint.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Raw& p : raw) centre += p.ned;
  if (!raw.empty()) centre /= static_cast<double>(raw.size());
  Eigen::Vector3d f0 = centre;
  Eigen::Matrix3d jacobian = Eigen::Matrix3d::Identity();
  if (in.frame) {
    f0 = NedToUtm(*in.frame, in.info.utm, centre);
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d step = Eigen::Vector3d::Unit(a);
      jacobian.col(a) =
          (NedToUtm(*in.frame, in.info.utm, centre + step) - NedToUtm(*in.frame, in.info.utm, centre - step)) / 2.0;
    }
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  xyz->resize(raw.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    const Eigen::Vector3d p = f0 + jacobian * (raw[i].ned - centre) - in.offset;
    (*xyz)[i] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }

  // PCL: one point per voxel (the one nearest its centre), then statistical
  // outlier removal among those.
  pcl::IndicesPtr kept(new pcl::Indices);
  if (o.voxel_gsd > 0 && gsd > 0 && !raw.empty()) {
    std::vector<Eigen::Vector3f> points(raw.size());
    std::vector<int> all(raw.size());
    for (size_t i = 0; i < raw.size(); ++i) points[i] = (*xyz)[i].getVector3fMap(), all[i] = static_cast<int>(i);
    const std::vector<int> thinned_indices = ThinToVoxels(points, all, o.voxel_gsd * gsd);
    kept->assign(thinned_indices.begin(), thinned_indices.end());
  } else {
    for (size_t i = 0; i < raw.size(); ++i) kept->push_back(static_cast<int>(i));
  }
  const size_t thinned = kept->size();
  if (o.outlier_neighbours > 0 && kept->size() > static_cast<size_t>(o.outlier_neighbours)) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(xyz);
    sor.setIndices(kept);
    sor.setMeanK(o.outlier_neighbours);
    sor.setStddevMulThresh(o.outlier_sigma);
    pcl::Indices inliers;
    sor.filter(inliers);
    std::sort(inliers.begin(), inliers.end());
    *kept = inliers;
  }
  DenseCloud& c = result.cloud;
  for (int i : *kept) {
    const Raw& p = raw[static_cast<size_t>(i)];
    c.xyz.push_back((*xyz)[i].getVector3fMap());
    c.rgb.push_back({p.bgr[2], p.bgr[1], p.bgr[0]});
    c.sigma_m.push_back(std::sqrt(p.sigma_disparity * p.sigma_disparity + p.sigma_pose * p.sigma_pose));
    c.sigma_pose_m.push_back(p.sigma_pose);
    c.pair.push_back(pair.index);
  }
  result.stats = {{"pair", pair.index},
                  {"valid", result.valid},
                  {"density", result.pixels ? static_cast<double>(result.valid) / result.pixels : 0.0},
                  {"thinned", thinned},
                  {"points", c.size()},
                  {"median_range_m", median_range},
                  {"gsd_m", gsd}};
  return result;
}

struct ChunkResult {
  long points = 0, valid = 0, pixels = 0;
};

ChunkResult WriteChunk(const DenseOptions& o, const DenseInputs& in, const Workspace& workspace, int chunk) {
  const int n = static_cast<int>(in.pairs.size());
  const std::pair<int, int> range = DenseChunkPairs(n, o, chunk);
  const int first = range.first, last = range.second;
  std::vector<PairResult> results(static_cast<size_t>(last - first));
  Progress progress(fmt::format("dense chunk {} pairs", chunk), last - first);
  ParallelFor(last - first, ThreadCount(o.threads), [&](int i, int) {
    results[static_cast<size_t>(i)] = DensePair(o, in, first + i);
    progress.Tick();
  });
  progress.Finish();

  DenseCloud cloud;
  cloud.offset_m = in.offset;
  nlohmann::json pairs = nlohmann::json::array();
  ChunkResult summary;
  for (const PairResult& r : results) {
    cloud.Append(r.cloud);
    pairs.push_back(r.stats);
    summary.valid += r.valid;
    summary.pixels += r.pixels;
  }
  summary.points = static_cast<long>(cloud.size());
  if (cloud.size() == 0) {
    throw Error(
        fmt::format("dense chunk {}: stereo matching found no 3D point in pairs {}..{} ({} pixels tried): "
                    "their images are blank, textureless or do not match, or the calibration is not the rig's",
                    chunk, first, last - 1, summary.pixels));
  }
  nlohmann::json info = {
      {"chunk", chunk},
      {"first_pair", first},
      {"last_pair", last - 1},
      {"crs", in.info.georeferenced ? fmt::format("EPSG:{}", in.info.utm.Epsg()) : "none"},
      {"epsg", in.info.georeferenced ? in.info.utm.Epsg() : 0},
      {"axes", in.info.georeferenced ? "x easting, y northing, z ellipsoidal height (m, up); add offset_m for the CRS"
                                     : "the world frame (the first left camera's, m); add offset_m"},
      {"pairs", pairs}};
  workspace.CreateDirectories();
  fs::create_directories(workspace.Dense().dir);
  WriteDenseCloud(cloud, info, workspace.Dense().Cloud(chunk).string(), workspace.Dense().CloudInfo(chunk).string());
  spdlog::info("dense chunk {}: pairs {}..{}, {} points ({:.1f} % of pixels matched)", chunk, first, last - 1,
               summary.points, summary.pixels ? 100.0 * summary.valid / summary.pixels : 0.0);
  return summary;
}

void WriteDenseManifest(const DenseOptions& o, const Workspace& workspace, const DenseSummary& s) {
  StageManifest manifest("dense", workspace.DenseInputs(), {}, DenseOptions::Table().Values(o));
  for (int k = 0; k < s.chunks; ++k) {
    for (const fs::path& p : workspace.DenseChunkOutputs(k)) manifest.outputs.push_back(p);
  }
  manifest.summary = {{"pairs", s.pairs}, {"chunks", s.chunks}, {"points", s.points}, {"mean_density", s.mean_density}};
  manifest.wall_time_s = s.wall_time_s;
  WriteStageManifest(manifest, workspace.Dense().Manifest());
}

}  // namespace

DenseSummary RunDense(const DenseOptions& options, const Workspace& workspace, int chunk) {
  const Timer timer = StartStage("dense", options);
  const DenseInputs in = LoadInputs(workspace);
  DenseSummary s;
  s.pairs = static_cast<int>(in.pairs.size());
  s.chunks = DenseChunkCount(s.pairs, options);
  if (chunk >= s.chunks) {
    throw OptionError(fmt::format("--chunk {}: the survey's {} pairs make {} chunks of {} (0..{})", chunk, s.pairs,
                                  s.chunks, options.chunk_pairs, s.chunks - 1));
  }
  long valid = 0, pixels = 0;
  for (int k = (chunk < 0 ? 0 : chunk); k < (chunk < 0 ? s.chunks : chunk + 1); ++k) {
    const ChunkResult r = WriteChunk(options, in, workspace, k);
    s.points += r.points;
    valid += r.valid;
    pixels += r.pixels;
  }
  s.mean_density = pixels ? static_cast<double>(valid) / pixels : 0.0;
  s.wall_time_s = timer.ElapsedSeconds();
  if (chunk < 0) WriteDenseManifest(options, workspace, s);
  spdlog::info("dense: {} pairs, {} points, {:.2f} pairs/s",
               chunk < 0 ? s.pairs : std::min(options.chunk_pairs, s.pairs), s.points,
               (chunk < 0 ? s.pairs : options.chunk_pairs) / std::max(1e-9, s.wall_time_s));
  return s;
}

DenseSummary MergeDense(const DenseOptions& options, const Workspace& workspace) {
  const Timer timer = StartStage("dense (merge)", options);
  DenseSummary s;
  s.pairs = static_cast<int>(ReadImageList(workspace.Ingest().Images().string()).size());
  s.chunks = DenseChunkCount(s.pairs, options);
  double valid = 0, pairs = 0;
  for (int k = 0; k < s.chunks; ++k) {
    const fs::path path = workspace.Dense().CloudInfo(k);
    if (!fs::exists(path) || !fs::exists(workspace.Dense().Cloud(k))) {
      throw IoError(path.string(), fmt::format("chunk {} of {} missing: run seamap dense --chunk {}", k, s.chunks, k));
    }
    const nlohmann::json info = ReadDenseCloudInfo(path.string());
    s.points += info.value("points", 0L);
    for (const auto& p : info["pairs"]) {
      valid += p.value("density", 0.0);
      pairs += 1;
    }
  }
  s.mean_density = pairs > 0 ? valid / pairs : 0.0;
  s.wall_time_s = timer.ElapsedSeconds();
  WriteDenseManifest(options, workspace, s);
  return s;
}

}  // namespace seamap
