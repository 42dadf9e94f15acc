#include "dem_metrics.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "seamap/core/error.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/geo/geodesy.h"
#include "seamap/geo/raster.h"

namespace seamap {
namespace {

struct Cell {
  double x, y;
  float z, sigma;
};

struct ErrorStats {
  double bias = 0, rms = 0, median_abs = 0, p95 = 0, sigma_ratio = 0;
  long count = 0;
  nlohmann::json Json() const {
    return {{"count", count}, {"bias_m", bias}, {"rms_m", rms}, {"median_abs_m", median_abs}, {"p95_abs_m", p95},
            {"rms_error_over_sigma", sigma_ratio}};
  }
};

// Where a DEM cell is compared with the truth: its position rotated by `yaw`
// (radians, counter-clockwise in the CRS) about (cx, cy), then shifted by (dx, dy).
struct Placement {
  double dx = 0, dy = 0, yaw = 0, cx = 0, cy = 0;
  // (Written so that yaw 0 is exactly the shift.)
  double X(double x, double y) const { return x + dx + ((std::cos(yaw) - 1) * (x - cx) - std::sin(yaw) * (y - cy)); }
  double Y(double x, double y) const { return y + dy + (std::sin(yaw) * (x - cx) + (std::cos(yaw) - 1) * (y - cy)); }
};

// Errors of the cells against the truth through `at`: DEM(x) - truth(at(x)).
ErrorStats Errors(const std::vector<Cell>& cells, const GeoRaster& truth, const Placement& at, bool full) {
  ErrorStats s;
  std::vector<double> abs_errors;
  double sum = 0, sum2 = 0, ratio2 = 0;
  for (const Cell& c : cells) {
    const double t = truth.Sample(0, at.X(c.x, c.y), at.Y(c.x, c.y));
    if (std::isnan(t)) continue;
    const double e = c.z - t;
    sum += e;
    sum2 += e * e;
    if (full) {
      abs_errors.push_back(std::abs(e));
      ratio2 += e * e / (double(c.sigma) * c.sigma);
    }
    ++s.count;
  }
  if (s.count == 0) return s;
  s.bias = sum / s.count;
  s.rms = std::sqrt(sum2 / s.count);
  if (full) {
    std::sort(abs_errors.begin(), abs_errors.end());
    s.median_abs = abs_errors[abs_errors.size() / 2];
    s.p95 = abs_errors[std::min(abs_errors.size() - 1, abs_errors.size() * 95 / 100)];
    s.sigma_ratio = std::sqrt(ratio2 / s.count);
  }
  return s;
}

// A stereo pair at its optimised pose: the world into each camera, and the
// left camera's horizontal position (NED).
struct PairView {
  Rigid3 left_from_world, right_from_world;
  Eigen::Vector2d centre;
};

// The pairs' views, bucketed by their centres in squares of `bucket` metres
// (at least a view's horizontal reach): a point's views are in its square
// and the eight around it.
struct ViewIndex {
  std::vector<PairView> views;
  double bucket = 1;
  std::map<std::pair<long, long>, std::vector<int>> grid;
};

ViewIndex IndexViews(const RigFile& rig, const std::vector<ImagePair>& pairs, const std::vector<PosePrior>& poses) {
  ViewIndex index;
  double radius = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const Rigid3 world_from_left = poses[k].WorldFromVehicle() * pairs[k].VehicleFromCamera(rig.vehicle_from_camera);
    index.views.push_back({world_from_left.Inverse(), rig.stereo.right_from_left * world_from_left.Inverse(),
                           world_from_left.translation.head<2>()});
    if (std::isfinite(poses[k].altitude_m)) radius = std::max(radius, poses[k].altitude_m);
  }
  // A generous horizontal reach of a view (the half diagonal at twice the altitude).
  const PinholeCamera& l = rig.stereo.left;
  radius = std::max(radius, 5.0) * 2 * std::hypot(l.width, l.height) / (2 * l.fx);
  index.bucket = std::max(1.0, radius);
  const double bucket = index.bucket;
  for (size_t k = 0; k < index.views.size(); ++k) {
    const Eigen::Vector2d& centre = index.views[k].centre;
    index.grid[{std::lround(std::floor(centre.x() / bucket)), std::lround(std::floor(centre.y() / bucket))}]
        .push_back(static_cast<int>(k));
  }
  return index;
}

// Whether both cameras of some pair see `ned` (the mission's NED frame) in
// their images.
bool SeenByAPair(const ViewIndex& index, const StereoRig& stereo, const Eigen::Vector3d& ned) {
  const double bucket = index.bucket;
  const long bx = std::lround(std::floor(ned.x() / bucket)), by = std::lround(std::floor(ned.y() / bucket));
  for (long i = bx - 1; i <= bx + 1; ++i) {
    for (long j = by - 1; j <= by + 1; ++j) {
      auto it = index.grid.find({i, j});
      if (it == index.grid.end()) continue;
      for (int k : it->second) {
        const Eigen::Vector3d pl = index.views[k].left_from_world * ned, pr = index.views[k].right_from_world * ned;
        if (pl.z() <= 0 || pr.z() <= 0) continue;
        if (stereo.left.InImage(stereo.left.Project(pl)) && stereo.right.InImage(stereo.right.Project(pr))) return true;
      }
    }
  }
  return false;
}

// The fraction of the surveyed footprint (cells whose true seafloor point,
// through the horizontal shift, both cameras of some pair see at its
// optimised pose) that has a DEM value.
nlohmann::json Completeness(const GeoRaster& dem, const GeoRaster& truth, double dx, double dy,
                            const Workspace& workspace) {
  const IngestFiles ingest = workspace.Ingest();
  const OptimizeFiles optimize = workspace.Optimize();
  if (!fs::exists(optimize.Poses()) || !fs::exists(optimize.Rig())) return nullptr;
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  const RigFile rig = ReadRigFile(optimize.Rig().string());
  const std::vector<ImagePair> pairs = ReadImageList(ingest.Images().string());
  const std::vector<PosePrior> poses = ReadPosePriors(optimize.Poses().string());
  if (!info.georeferenced || pairs.size() != poses.size()) return nullptr;
  const LocalNedFrame frame(info.origin);
  const ViewIndex index = IndexViews(rig, pairs, poses);
  long footprint = 0, covered = 0;
  // Cells of the DEM's grid, over its extent grown by a margin.
  const int margin = static_cast<int>(std::ceil(0.5 / dem.cell_size_m));
  for (int r = -margin; r < dem.Height() + margin; ++r) {
    for (int c = -margin; c < dem.Width() + margin; ++c) {
      const double x = dem.CellX(c), y = dem.CellY(r);
      const double h = truth.Sample(0, x + dx, y + dy);
      if (std::isnan(h)) continue;
      const Eigen::Vector2d ll = UtmToGeodetic(Eigen::Vector2d(x, y), info.utm);
      const Eigen::Vector3d ned = frame.ToNed({ll.x(), ll.y(), h});
      if (!SeenByAPair(index, rig.stereo, ned)) continue;
      ++footprint;
      if (r >= 0 && c >= 0 && r < dem.Height() && c < dem.Width() && !std::isnan(dem.bands[0].at<float>(r, c))) {
        ++covered;
      }
    }
  }
  return {{"footprint_cells", footprint},
          {"covered_cells", covered},
          {"fraction", footprint ? static_cast<double>(covered) / footprint : 0.0}};
}

// The rigid horizontal placement (shift and yaw about the cells' centroid)
// of least RMS, by Gauss-Newton from the best shift `start` (the truth's
// slopes by central differences over one of its cells). A survey that is
// right but for a small rotation about the vertical (within the compass's
// sigma) is far off by the shift alone at its edges.
Placement BestRigid(const std::vector<Cell>& cells, const GeoRaster& truth, Placement start) {
  for (const Cell& c : cells) start.cx += c.x / cells.size(), start.cy += c.y / cells.size();
  Placement best = start;
  double best_rms = Errors(cells, truth, best, false).rms;
  const double h = truth.cell_size_m;
  for (int iteration = 0; iteration < 20; ++iteration) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (const Cell& c : cells) {
      const double x = best.X(c.x, c.y), y = best.Y(c.x, c.y);
      const double t = truth.Sample(0, x, y);
      const double gx = (truth.Sample(0, x + h, y) - truth.Sample(0, x - h, y)) / (2 * h);
      const double gy = (truth.Sample(0, x, y + h) - truth.Sample(0, x, y - h)) / (2 * h);
      if (!std::isfinite(t) || !std::isfinite(gx) || !std::isfinite(gy)) continue;
      // d(at)/d(yaw) is the placed point's offset from the centre, turned by 90 degrees.
      const Eigen::Vector3d jacobian(gx, gy, -gx * (y - best.dy - best.cy) + gy * (x - best.dx - best.cx));
      normal += jacobian * jacobian.transpose();
      rhs += jacobian * (c.z - t);
    }
    if (normal.determinant() <= 0) break;
    const Eigen::Vector3d step = normal.ldlt().solve(rhs);
    Placement next = best;
    next.dx += step.x(), next.dy += step.y(), next.yaw += step.z();
    const ErrorStats s = Errors(cells, truth, next, false);
    if (s.count < static_cast<long>(cells.size() * 9 / 10) || s.rms >= best_rms) break;
    const bool converged = best_rms - s.rms < 1e-6 * best_rms;
    best = next;
    best_rms = s.rms;
    if (converged) break;
  }
  return best;
}

}  // namespace

nlohmann::json DemMetrics(const fs::path& dem_path, const fs::path& truth_path, const Workspace& workspace) {
  const GeoRaster dem = ReadGeoTiff(dem_path.string());
  const GeoRaster truth = ReadGeoTiff(truth_path.string());
  if (dem.epsg != truth.epsg) {
    throw InputError(dem_path.string(), 0,
                     "EPSG " + std::to_string(dem.epsg) + " differs from the truth's " + std::to_string(truth.epsg));
  }
  if (dem.bands.size() < 2) throw FormatError(dem_path.string(), "expected the bands elevation_m and sigma_m");
  std::vector<Cell> cells;
  for (int r = 0; r < dem.Height(); ++r) {
    for (int c = 0; c < dem.Width(); ++c) {
      const float z = dem.bands[0].at<float>(r, c);
      if (!std::isnan(z)) cells.push_back({dem.CellX(c), dem.CellY(r), z, dem.bands[1].at<float>(r, c)});
    }
  }
  if (cells.empty()) throw InputError(dem_path.string(), 0, "the DEM has no valid cell");
  // The best horizontal shift (least RMS), coarse to fine over +-3 m, on a
  // subsample of the cells.
  std::vector<Cell> sample;
  const size_t stride = std::max<size_t>(1, cells.size() / 100000);
  for (size_t i = 0; i < cells.size(); i += stride) sample.push_back(cells[i]);
  double best = 1e300, bx = 0, by = 0;
  for (const auto& [step, span] : {std::pair{0.1, 3.0}, {0.01, 0.1}, {0.001, 0.01}}) {
    const double cx = bx, cy = by;
    for (double dx = cx - span; dx <= cx + span + 1e-9; dx += step) {
      for (double dy = cy - span; dy <= cy + span + 1e-9; dy += step) {
        const ErrorStats s = Errors(sample, truth, {dx, dy}, false);
        // Most of the cells must overlap the truth.
        if (s.count < static_cast<long>(sample.size() * 9 / 10) || s.rms >= best) continue;
        best = s.rms;
        bx = dx;
        by = dy;
      }
    }
  }
  const Placement rigid = BestRigid(sample, truth, {bx, by});
  nlohmann::json j = {{"cells", cells.size()},
                      {"cell_size_m", dem.cell_size_m},
                      {"raw", Errors(cells, truth, {}, true).Json()},
                      {"horizontal_shift_m", {bx, by}},
                      {"aligned", Errors(cells, truth, {bx, by}, true).Json()},
                      {"rigid_horizontal",
                       {{"shift_m", {rigid.dx, rigid.dy}},
                        {"yaw_deg", rigid.yaw * 180 / M_PI},
                        {"about_m", {rigid.cx, rigid.cy}},
                        {"errors", Errors(cells, truth, rigid, true).Json()}}}};
  const nlohmann::json completeness = Completeness(dem, truth, bx, by, workspace);
  if (!completeness.is_null()) j["completeness"] = completeness;
  return j;
}

}  // namespace seamap
