#include "seamap/report/report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/timer.h"
#include "seamap/core/version.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "svg_plot.h"

namespace seamap {
namespace {

using report::Escape;
using report::SvgPlot;

std::string UtcTime(double unix_s) {
  const std::time_t t = static_cast<std::time_t>(std::floor(unix_s));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string Row(const std::string& key, const std::string& value) {
  return "<tr><th>" + Escape(key) + "</th><td>" + Escape(value) + "</td></tr>\n";
}

std::string JsonValueText(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{:.4g}", v.get<double>());
  return v.dump();
}

// CRS of a product, by kind (rasters will carry theirs in the file).
std::string ProductCrs(const fs::path& p, const MissionInfo& info) {
  const std::string ext = p.extension().string();
  if (ext == ".geojson") return "EPSG:4326";
  if (ext == ".csv") {
    return info.georeferenced ? fmt::format("EPSG:4326 (latitude/longitude) and local NED at {:.7f}, {:.7f}",
                                            info.origin.latitude_deg, info.origin.longitude_deg)
                              : "local (first left camera frame)";
  }
  return "";
}

}  // namespace

ReportSummary RunReport(const ReportOptions& options, const Workspace& workspace) {
  LogStageHeading("report");
  Timer timer;
  const IngestFiles ingest = workspace.Ingest();
  const ProductFiles products = workspace.Products();
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  const RigFile rig = ReadRigFile(ingest.Rig().string());
  const std::vector<ImagePair> pairs = ReadImageList(ingest.Images().string());
  const std::vector<PosePrior> priors = ReadPosePriors(ingest.PosePriors().string());
  const std::vector<PositionFix> fixes = ReadFixes(ingest.Fixes().string());
  const std::vector<TrajectoryRow> trajectory = ReadTrajectoryCsv(products.TrajectoryCsv().string());
  const nlohmann::json ingest_manifest = nlohmann::json::parse(ReadTextFile(ingest.Manifest()));

  // Mission summary.
  double track_m = 0.0;
  std::vector<cv::Point2f> positions;
  for (size_t i = 0; i < trajectory.size(); ++i) {
    if (!trajectory[i].has_camera) continue;
    const Eigen::Vector3d& p = trajectory[i].world_from_camera.translation;
    positions.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    if (positions.size() > 1) {
      track_m += std::hypot(positions.back().x - positions[positions.size() - 2].x,
                            positions.back().y - positions[positions.size() - 2].y);
    }
  }
  double hull_area_m2 = 0.0;
  if (positions.size() >= 3) {
    std::vector<cv::Point2f> hull;
    cv::convexHull(positions, hull);
    hull_area_m2 = cv::contourArea(hull);
  }
  const double t0 = pairs.empty() ? 0 : pairs.front().time_s, t1 = pairs.empty() ? 0 : pairs.back().time_s;
  std::string summary = "<table>\n";
  summary += Row("mission", info.name);
  summary += Row("layout", MissionSourceName(info.source));
  summary += Row("input", info.input_path);
  if (info.georeferenced) {
    summary += Row("origin (WGS84)", fmt::format("{:.7f}, {:.7f}", info.origin.latitude_deg, info.origin.longitude_deg));
    summary += Row("output CRS", fmt::format("WGS 84 / UTM zone {} (EPSG:{})", info.utm.Name(), info.utm.Epsg()));
  } else {
    summary += Row("georeferencing", "none: camera-only survey, world = first left camera");
  }
  summary += Row("image pairs", std::to_string(pairs.size()));
  summary += Row("images", fmt::format("{}x{} px, focal {:.1f} px, baseline {:.3f} m", rig.stereo.left.width,
                                       rig.stereo.left.height, rig.stereo.left.fx, rig.stereo.BaselineM()));
  if (!info.georeferenced || t0 > 1e8) {
    summary += Row("time span", info.georeferenced ? UtcTime(t0) + " to " + UtcTime(t1) : fmt::format("{:.1f} s", t1 - t0));
  }
  summary += Row("duration", fmt::format("{:.1f} min", (t1 - t0) / 60.0));
  summary += Row("track length (left camera)", fmt::format("{:.1f} m", track_m));
  summary += Row("area (convex hull of the camera track)", fmt::format("{:.0f} m²", hull_area_m2));
  summary += Row("absolute fixes", fmt::format("{} ({} accepted)", fixes.size(),
                                               std::count_if(fixes.begin(), fixes.end(),
                                                             [](const PositionFix& f) { return f.accepted; })));
  summary += "</table>\n";

  // Trajectory plots: navigation prior vs the current trajectory product, fixes.
  std::vector<double> prior_n, prior_e, final_n, final_e, t_rel, sigma_h, depth;
  for (const PosePrior& p : priors) {
    if (!p.has_prior) continue;
    prior_n.push_back(p.position_ned_m.x());
    prior_e.push_back(p.position_ned_m.y());
  }
  for (const TrajectoryRow& r : trajectory) {
    if (!r.has_camera) continue;
    const Eigen::Vector3d p = r.has_vehicle ? r.position_ned_m : r.world_from_camera.translation;
    final_n.push_back(p.x());
    final_e.push_back(p.y());
    t_rel.push_back(r.time_s - t0);
    sigma_h.push_back(std::hypot(r.sigma[0], r.sigma[1]) / std::sqrt(2.0));
    depth.push_back(p.z());
  }
  SvgPlot plan("Plan view", "east (m)", "north (m)", /*equal_aspect=*/true);
  if (!prior_n.empty()) plan.AddLine(prior_e, prior_n, "#999999", "navigation prior", /*dashed=*/true);
  plan.AddLine(final_e, final_n, "#1f77b4", "trajectory product");
  std::vector<double> fa_n, fa_e, fr_n, fr_e;
  for (const PositionFix& f : fixes) {
    (f.accepted ? fa_n : fr_n).push_back(f.position_ned_m.x());
    (f.accepted ? fa_e : fr_e).push_back(f.position_ned_m.y());
  }
  if (!fa_n.empty()) plan.AddPoints(fa_e, fa_n, "#2ca02c", "fixes (accepted)");
  if (!fr_n.empty()) plan.AddPoints(fr_e, fr_n, "#d62728", "fixes (rejected)");
  SvgPlot sigma("Horizontal uncertainty", "time since the first pair (s)", "1-sigma (m)");
  sigma.AddLine(t_rel, sigma_h, "#ff7f0e", "sigma_h of the trajectory product");
  SvgPlot depth_plot("Depth", "time since the first pair (s)", "depth (m, down)");
  depth_plot.AddLine(t_rel, depth, "#17becf", info.georeferenced ? "vehicle depth" : "camera z");

  // Stages: each stage's manifest summary.
  std::string stages;
  for (const auto& [name, manifest] : {std::pair<std::string, nlohmann::json>{"ingest", ingest_manifest}}) {
    stages += "<h3>" + Escape(name) + "</h3>\n<table>\n";
    for (const auto& [k, v] : manifest["summary"].items()) stages += Row(k, JsonValueText(v));
    // Wall times stay in the stage manifests: products are byte-identical across reruns.
    stages += "</table>\n<details><summary>options</summary><table>\n";
    for (const auto& [k, v] : manifest["options"].items()) stages += Row(k, JsonValueText(v));
    stages += "</table></details>\n";
  }

  // Provenance.
  // Each stage's effective options are in its section above; the run
  // configuration file also holds the profile and resources, which do not
  // change any product, so it is not hashed here.
  std::string provenance = "<table>\n" + Row("seamap version", SeamapVersion());
  for (const auto& input : ingest_manifest["inputs"]) {
    std::string v = input.contains("bytes") ? fmt::format("{} bytes", input["bytes"].get<uintmax_t>()) : "";
    if (input.contains("files")) v = fmt::format("{} files, ", input["files"].get<uintmax_t>()) + v;
    if (input.contains("fnv1a64")) v += ", fnv1a64 " + input["fnv1a64"].get<std::string>();
    provenance += Row(input["path"].get<std::string>(), v);
  }
  provenance += "</table>\n";

  std::string html = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>seamap report: )" + Escape(info.name) + R"(</title>
<style>
body { font-family: sans-serif; max-width: 1000px; margin: 2em auto; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.5em 0; } th, td { text-align: left; padding: 2px 12px 2px 0; vertical-align: top; }
th { font-weight: normal; color: #555; } .plots svg { margin: 0.5em 0; border: 1px solid #eee; }
</style></head><body>
<h1>seamap report: )" + Escape(info.name) + R"(</h1>
<h2>Mission</h2>
)" + summary + R"(<h2>Trajectory</h2>
<div class="plots">
)" + plan.Render(900, 640) + sigma.Render(900, 300) + depth_plot.Render(900, 300) + R"(</div>
<h2>Stages</h2>
)" + stages + R"(<h2>Provenance</h2>
)" + provenance + R"(</body></html>
)";
  WriteFileAtomic(products.Report(), html);

  // The product manifest: every file in products/ with its CRS, size and checksum.
  nlohmann::json list = nlohmann::json::array();
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(products.dir)) {
    if (e.is_regular_file() && e.path() != products.Manifest() && e.path().filename().string()[0] != '.') {
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& p : files) {
    list.push_back({{"path", p.filename().string()},
                    {"bytes", fs::file_size(p)},
                    {"fnv1a64", FileChecksum(p)},
                    {"crs", ProductCrs(p, info)}});
  }
  const nlohmann::json manifest = {{"seamap_format", "product_manifest"}, {"format_version", 1},
                                   {"seamap_version", SeamapVersion()},   {"mission", info.name},
                                   {"products", list}};
  WriteFileAtomic(products.Manifest(), manifest.dump(2) + "\n");

  ReportSummary s;
  s.num_products = static_cast<int>(list.size());
  s.wall_time_s = timer.ElapsedSeconds();
  spdlog::info("wrote {} and {} ({} products)", products.Report().string(), products.Manifest().string(), s.num_products);
  return s;
}

}  // namespace seamap
