#include "seamap/report/report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "dem_section.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/stage.h"
#include "seamap/core/timer.h"
#include "seamap/core/version.h"
#include "seamap/formats/fixes.h"
#include "seamap/formats/image_list.h"
#include "seamap/formats/loops.h"
#include "seamap/formats/mission_info.h"
#include "seamap/formats/odometry.h"
#include "seamap/formats/pose_priors.h"
#include "seamap/formats/rig.h"
#include "seamap/formats/trajectory.h"
#include "seamap/geo/raster.h"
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
using report::DemSection;
using report::MeshSection;

std::string JsonValueText(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{:.4g}", v.get<double>());
  return v.dump();
}

// CRS of a product, by kind (rasters will carry theirs in the file).
std::string ProductCrs(const fs::path& p, const MissionInfo& info) {
  const std::string ext = p.extension().string();
  const std::string local = info.georeferenced ? fmt::format("local NED at {:.7f}, {:.7f}", info.origin.latitude_deg,
                                                             info.origin.longitude_deg)
                                               : "local (first left camera frame)";
  if (ext == ".geojson") return "EPSG:4326";
  if (ext == ".tif") return fmt::format("EPSG:{}", RasterEpsg(p.string()));
  const std::string name = p.filename().string();
  const bool in_tiles = p.parent_path().parent_path().filename() == "tiles" || p.parent_path().filename() == "tiles";
  if (ext == ".png") {
    return in_tiles ? "none (a texture atlas)" : "none (a preview)";
  }
  if (ext == ".mtl") return "none (a material)";
  const std::string utm = info.georeferenced ? fmt::format("EPSG:{}", info.utm.Epsg()) : local;
  if (in_tiles) return utm + " less the offset in tiles/index.json";
  if (name == "mesh.prj") return utm;
  if (name == "mesh.ply" || name == "mesh.obj" || name == "mesh.georef.json") {
    return utm + " less the offset in mesh.georef.json";
  }
  if (p.filename() == "sparse_points.ply" || p.filename() == "sparse_points.georef.json") {
    return info.georeferenced ? fmt::format("EPSG:{} less the offset in sparse_points.georef.json", info.utm.Epsg())
                              : local + " less the offset in sparse_points.georef.json";
  }
  if (p.filename() == "loops.csv") return "none (relative poses between left cameras)";
  if (ext == ".g2o") return local + " (left cameras)";
  if (ext == ".csv") {
    return info.georeferenced ? fmt::format("EPSG:4326 (latitude/longitude) and local NED at {:.7f}, {:.7f}",
                                            info.origin.latitude_deg, info.origin.longitude_deg)
                              : "local (first left camera frame)";
  }
  return "";
}

// The navigation front end: each sensor log's counts, the fixes' gate, the
// estimated sensor errors; the solution against the fixes over time and the
// normalised innovations against their expected (chi, 2 dof) distribution.
std::string NavigationSection(const std::vector<PosePrior>& nav, const std::vector<PositionFix>& fixes,
                              const nlohmann::json& d, double t0) {
  std::string html = "<h2>Navigation</h2>\n<table>\n";
  html += Row("navigation source", JsonValueText(d.value("navigation", nlohmann::json("?"))));
  if (d.contains("fixes")) {
    const nlohmann::json& f = d["fixes"];
    html += Row("fixes tested / accepted / rejected",
                fmt::format("{} / {} / {} (gate chi-square {:.2f}; {:.2f} good fixes expected rejected)",
                            f["tested"].get<int>(), f["accepted"].get<int>(), f["rejected"].get<int>(),
                            f["gate_chi2"].get<double>(), f["expected_false_rejections"].get<double>()));
  }
  if (d.contains("drift")) {
    const nlohmann::json& r = d["drift"];
    html += Row("dead reckoning vs solution",
                fmt::format("{:.2f} m at the end ({:.2f} % of {:.1f} m), {:.2f} m at most",
                            r["dr_minus_smoothed_final_m"].get<double>(), r["dr_drift_percent"].get<double>(),
                            r["distance_m"].get<double>(), r["dr_minus_smoothed_max_m"].get<double>()));
  }
  if (d.contains("error_model")) {
    const nlohmann::json& e = d["error_model"];
    auto pm = [&](const char* k, const char* s, double scale, const char* unit) {
      return fmt::format("{:.3f} ± {:.3f} {}", e[k].get<double>() * scale, e[s].get<double>() * scale, unit);
    };
    html += Row("compass bias", pm("heading_bias_rad", "heading_bias_sigma_rad", 180 / M_PI, "deg"));
    html += Row("compass deviation (cos, sin)",
                pm("deviation_cos_rad", "deviation_cos_sigma_rad", 180 / M_PI, "deg") + ", " +
                    pm("deviation_sin_rad", "deviation_sin_sigma_rad", 180 / M_PI, "deg"));
    html += Row("DVL scale error", pm("dvl_scale", "dvl_scale_sigma", 100, "%"));
  }
  html += "</table>\n";
  if (d.contains("sensors") && !d["sensors"].empty()) {
    html +=
        "<table>\n<tr><th>sensor</th><th>format</th><th>records</th><th>used</th><th>bad</th><th>time "
        "backwards</th><th>no date</th><th>implausible</th><th>gaps</th><th>longest gap</th><th>file</th></tr>\n";
    std::string skipped;
    for (const auto& s : d["sensors"]) {
      html += fmt::format(
          "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
          "<td>{}</td><td>{:.2f} s</td><td>{}</td></tr>\n",
          Escape(s["type"]), Escape(s["format"]), s["records"].get<int64_t>(), s["used"].get<int64_t>(),
          s["bad"].get<int64_t>(), s["backwards"].get<int64_t>(), s["no_time"].get<int64_t>(),
          s.value("implausible", int64_t{0}), s["gaps"].get<int64_t>(), s["max_gap_s"].get<double>(),
          Escape(s["file"]));
      for (const auto& k : s.value("skipped", nlohmann::json::array())) {
        skipped += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td></tr>\n", Escape(s["type"]), Escape(k["where"]),
                               Escape(k["why"]));
      }
    }
    html += "</table>\n";
    if (!skipped.empty()) {
      html +=
          "<h3>Skipped navigation records</h3>\n<p>Left out of the solution (the first 200 of each log).</p>\n"
          "<table>\n<tr><th>sensor</th><th>record</th><th>why</th></tr>\n" +
          skipped + "</table>\n";
    }
  }
  if (fixes.empty()) return html;
  // Position vs fixes, north and east over time, with the solution's 2-sigma band.
  html += "<div class=\"plots\">\n";
  for (int axis = 0; axis < 2; ++axis) {
    const char* name = axis == 0 ? "north" : "east";
    std::vector<double> t, v, lo, hi, ta, va, tr, vr;
    const size_t stride = std::max<size_t>(1, nav.size() / 1500);  // keep the page small for long missions
    for (size_t k = 0; k < nav.size(); k += stride) {
      const PosePrior& p = nav[k];
      t.push_back(p.time_s - t0);
      v.push_back(p.position_ned_m[axis]);
      const double s = 2 * std::sqrt(p.covariance(axis, axis));
      lo.push_back(v.back() - s);
      hi.push_back(v.back() + s);
    }
    for (const PositionFix& f : fixes) {
      (f.accepted ? ta : tr).push_back(f.time_s - t0);
      (f.accepted ? va : vr).push_back(f.position_ned_m[axis]);
    }
    SvgPlot plot(fmt::format("Solution vs fixes: {}", name), "time since the first pair (s)",
                 fmt::format("{} (m)", name));
    plot.AddLine(t, v, "#1f77b4", "smoothed solution");
    plot.AddLine(t, lo, "#aec7e8", "2 sigma", /*dashed=*/true);
    plot.AddLine(t, hi, "#aec7e8", "", /*dashed=*/true);
    if (!ta.empty()) plot.AddPoints(ta, va, "#2ca02c", "fixes (accepted)");
    if (!tr.empty()) plot.AddPoints(tr, vr, "#d62728", "fixes (rejected)");
    html += plot.Render(900, 300);
  }
  // Normalised innovations: sqrt of the squared Mahalanobis distance, 2 dof.
  const double bin = 0.25;
  std::vector<int> counts(24, 0);
  int n = 0;
  for (const PositionFix& f : fixes) {
    if (!std::isfinite(f.mahalanobis2)) continue;
    ++n;
    counts[std::min<size_t>(counts.size() - 1, static_cast<size_t>(std::sqrt(f.mahalanobis2) / bin))]++;
  }
  if (n > 0) {
    std::vector<double> hx, hy, ex, ey;
    for (size_t i = 0; i < counts.size(); ++i) {
      const double a = i * bin, b = a + bin, density = counts[i] / (n * bin);
      hx.insert(hx.end(), {a, a, b, b});
      hy.insert(hy.end(), {0.0, density, density, 0.0});
    }
    for (double x = 0; x <= counts.size() * bin; x += 0.05) {
      ex.push_back(x);
      ey.push_back(x * std::exp(-x * x / 2));  // chi distribution, 2 dof
    }
    SvgPlot hist(fmt::format("Fix innovations ({} fixes; the last bin holds everything beyond)", n),
                 "normalised innovation (Mahalanobis distance)", "density");
    hist.AddLine(hx, hy, "#9467bd", "fixes");
    hist.AddLine(ex, ey, "#555555", "expected (chi, 2 dof)", /*dashed=*/true);
    html += hist.Render(900, 300);
  }
  html += "</div>\n";
  return html;
}

bool CheckReferenceDem(const ReportOptions& o, std::string* why) {
  if (o.reference_dem.empty()) return true;
  const std::string ext = fs::path(o.reference_dem).extension().string();
  if (ext == ".tif" || ext == ".tiff") return true;
  *why = "reference_dem: expected a GeoTIFF (.tif or .tiff), found '" + o.reference_dem + "'";
  return false;
}

// The mission table: the survey's source, georeferencing, images and time
// span, the left camera track's length and convex hull area, the fixes.
std::string MissionSection(const MissionInfo& info, const RigFile& rig, const std::vector<ImagePair>& pairs,
                           const std::vector<PositionFix>& fixes, const std::vector<TrajectoryRow>& trajectory,
                           double t0, double t1) {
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
  std::string summary = "<table>\n";
  summary += Row("mission", info.name);
  summary += Row("layout", MissionSourceName(info.source));
  summary += Row("input", info.input_path);
  if (info.georeferenced) {
    summary +=
        Row("origin (WGS84)", fmt::format("{:.7f}, {:.7f}", info.origin.latitude_deg, info.origin.longitude_deg));
    summary += Row("output CRS", fmt::format("WGS 84 / UTM zone {} (EPSG:{})", info.utm.Name(), info.utm.Epsg()));
  } else {
    summary += Row("georeferencing", "none: camera-only survey, world = first left camera");
  }
  summary += Row("image pairs", std::to_string(pairs.size()));
  summary += Row("images", fmt::format("{}x{} px, focal {:.1f} px, baseline {:.3f} m", rig.stereo.left.width,
                                       rig.stereo.left.height, rig.stereo.left.fx, rig.stereo.BaselineM()));
  if (!info.georeferenced || t0 > 1e8) {
    summary +=
        Row("time span", info.georeferenced ? UtcTime(t0) + " to " + UtcTime(t1) : fmt::format("{:.1f} s", t1 - t0));
  }
  summary += Row("duration", fmt::format("{:.1f} min", (t1 - t0) / 60.0));
  summary += Row("track length (left camera)", fmt::format("{:.1f} m", track_m));
  summary += Row("area (convex hull of the camera track)", fmt::format("{:.0f} m²", hull_area_m2));
  summary +=
      Row("absolute fixes",
          fmt::format("{} ({} accepted)", fixes.size(),
                      std::count_if(fixes.begin(), fixes.end(), [](const PositionFix& f) { return f.accepted; })));
  summary += "</table>\n";
  return summary;
}

// The pairs ingest skipped for a bad image: a table, and marks on the plan view.
std::string SkippedImagesSection(const std::vector<SkippedPair>& skipped, SvgPlot* plan) {
  if (skipped.empty()) return "";
  std::vector<double> n, e;
  std::string rows;
  for (const SkippedPair& p : skipped) {
    if (p.north_east_m) {
      n.push_back(p.north_east_m->x());
      e.push_back(p.north_east_m->y());
    }
    rows += fmt::format("<tr><td>{}</td><td>{:.3f}</td><td>{}</td><td>{}</td></tr>\n",
                        Escape(p.line > 0 ? fmt::format("{}:{}", p.source, p.line) : p.source), p.time_s,
                        Escape(p.image), Escape(p.why));
  }
  if (!n.empty()) plan->AddPoints(e, n, "#9467bd", "skipped pairs (bad image)");
  return fmt::format(
      "<h3>Skipped image pairs</h3>\n<p>{} pairs left out of every stage for a bad image; the "
      "navigation bridges them.</p>\n<table>\n<tr><th>listed at</th><th>time (s)</th><th>image</th>"
      "<th>why</th></tr>\n{}</table>\n",
      skipped.size(), rows);
}

// Trajectory plots: the plan view (navigation prior vs the current trajectory
// product; the odometry and loop sections and the fixes add theirs), the
// horizontal uncertainty and the depth over time since `t0`.
struct TrajectoryPlots {
  SvgPlot plan, sigma, depth;
};

TrajectoryPlots MakeTrajectoryPlots(const std::vector<PosePrior>& priors, const std::vector<TrajectoryRow>& trajectory,
                                    double t0, bool optimized, bool georeferenced) {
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
  plan.AddLine(final_e, final_n, "#1f77b4", optimized ? "optimised trajectory" : "trajectory product");
  SvgPlot sigma("Horizontal uncertainty", "time since the first pair (s)", "1-sigma (m)");
  sigma.AddLine(t_rel, sigma_h, "#ff7f0e", "sigma_h of the trajectory product");
  SvgPlot depth_plot("Depth", "time since the first pair (s)", "depth (m, down)");
  depth_plot.AddLine(t_rel, depth, "#17becf", georeferenced ? "vehicle depth" : "camera z");
  return {std::move(plan), std::move(sigma), std::move(depth_plot)};
}

// The fixes on the plan view, accepted and rejected.
void AddFixes(const std::vector<PositionFix>& fixes, SvgPlot* plan) {
  std::vector<double> fa_n, fa_e, fr_n, fr_e;
  for (const PositionFix& f : fixes) {
    (f.accepted ? fa_n : fr_n).push_back(f.position_ned_m.x());
    (f.accepted ? fa_e : fr_e).push_back(f.position_ned_m.y());
  }
  if (!fa_n.empty()) plan->AddPoints(fa_e, fa_n, "#2ca02c", "fixes (accepted)");
  // A rejected fix may be far off (that is why it was rejected): it does not set the view.
  if (!fr_n.empty()) plan->AddPoints(fr_e, fr_n, "#d62728", "fixes (rejected)", /*extent=*/false);
}

// Visual odometry: its trajectory in the plan view, inliers per edge, and its
// drift from the navigation prior over time since `t0`.
std::string OdometrySection(const OdometryFiles& odometry, const ProductFiles& products,
                            const std::vector<PosePrior>& priors, double t0, SvgPlot* plan) {
  const std::vector<OdometryEdge> edges = ReadOdometryEdges(odometry.Edges().string());
  const std::vector<TrajectoryRow> odo = ReadTrajectoryCsv(products.TrajectoryOdometry().string());
  std::vector<double> on, oe, ei, et, ft, fi, drift_t, drift;
  for (size_t i = 0; i < odo.size(); ++i) {
    const Eigen::Vector3d p = odo[i].has_vehicle ? odo[i].position_ned_m : odo[i].world_from_camera.translation;
    on.push_back(p.x());
    oe.push_back(p.y());
    if (i < priors.size() && priors[i].has_prior && odo[i].has_vehicle) {
      drift_t.push_back(odo[i].time_s - t0);
      drift.push_back((odo[i].position_ned_m - priors[i].position_ned_m).head<2>().norm());
    }
  }
  plan->AddLine(oe, on, "#ff7f0e", "visual odometry alone");
  int ok = 0;
  for (const OdometryEdge& e : edges) {
    (e.status == EdgeStatus::kOk ? et : ft).push_back(e.time_to_s - t0);
    (e.status == EdgeStatus::kOk ? ei : fi).push_back(e.inliers);
    ok += e.status == EdgeStatus::kOk;
  }
  SvgPlot inliers("Odometry inliers per edge", "time since the first pair (s)", "inliers");
  inliers.AddPoints(et, ei, "#1f77b4", "ok");
  if (!ft.empty()) inliers.AddPoints(ft, fi, "#d62728", "failed or inconsistent");
  std::string html = "<h2>Visual odometry</h2>\n<table>\n" +
                     Row("edges ok", fmt::format("{} of {}", ok, edges.size())) + "</table>\n<div class=\"plots\">\n" +
                     inliers.Render(900, 300);
  if (!drift.empty()) {
    SvgPlot d("Odometry alone vs the navigation prior", "time since the first pair (s)", "horizontal distance (m)");
    d.AddLine(drift_t, drift, "#ff7f0e", "|odometry - prior|");
    html += d.Render(900, 300);
  }
  html += "</div>\n";
  return html;
}

// Loop closures: the accepted ones drawn between the two cameras on the plan
// view, the table's counts, and chi-square against overlap probability.
std::string LoopsSection(const ProductFiles& products, const std::vector<TrajectoryRow>& trajectory, SvgPlot* plan) {
  const std::vector<LoopClosure> loops = ReadLoopClosures(products.Loops().string());
  int accepted = 0;
  std::vector<double> p_acc, p_rej, c_acc, c_t;
  for (const LoopClosure& l : loops) {
    if (l.accepted) {
      ++accepted;
      if (static_cast<size_t>(l.to) < trajectory.size() && trajectory[l.from].has_camera) {
        const Eigen::Vector3d& a = trajectory[l.from].world_from_camera.translation;
        const Eigen::Vector3d& b = trajectory[l.to].world_from_camera.translation;
        plan->AddLine({a.y(), b.y()}, {a.x(), b.x()}, "#2ca02c", accepted == 1 ? "loop closures (accepted)" : "");
      }
    }
    (l.accepted ? p_acc : p_rej).push_back(l.probability);
    if (std::isfinite(l.chi2) && std::isfinite(l.probability)) {
      c_t.push_back(l.probability);
      c_acc.push_back(l.chi2);
    }
  }
  SvgPlot chi2("Loop closures: chi-square of the measured vs predicted relative pose", "overlap probability",
               "chi-square (6 dof)");
  chi2.AddPoints(c_t, c_acc, "#2ca02c", "measured");
  const auto appearance =
      std::count_if(loops.begin(), loops.end(), [](const LoopClosure& l) { return l.source == "appearance"; });
  return "<h2>Loop closures</h2>\n<table>\n" +
         Row("hypotheses tested", fmt::format("{} ({} from the footprints' overlap probability, {} from appearance)",
                                              loops.size(), loops.size() - appearance, appearance)) +
         Row("accepted", std::to_string(accepted)) + "</table>\n<div class=\"plots\">\n" + chi2.Render(900, 300) +
         "</div>\n";
}

// The optimised track with 2-sigma horizontal error ellipses (about 60 of
// them); "" unless the poses carry covariances.
std::string ErrorEllipsesPlot(const std::vector<PosePrior>& poses) {
  if (poses.empty() || !poses.front().has_prior) return "";
  SvgPlot ellipses("Optimised trajectory with 2-sigma horizontal error ellipses", "east (m)", "north (m)", true);
  std::vector<double> track_n, track_e;
  for (const PosePrior& p : poses) {
    track_n.push_back(p.position_ned_m.x());
    track_e.push_back(p.position_ned_m.y());
  }
  ellipses.AddLine(track_e, track_n, "#1f77b4", "optimised trajectory");
  const size_t step = std::max<size_t>(1, poses.size() / 60);
  bool first = true;
  for (size_t k = 0; k < poses.size(); k += step) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(poses[k].covariance.topLeftCorner<2, 2>());
    const Eigen::Vector2d axes = 2.0 * es.eigenvalues().cwiseMax(0).cwiseSqrt();
    std::vector<double> en, ee;
    for (int a = 0; a <= 48; ++a) {
      const double t = 2 * M_PI * a / 48;
      const Eigen::Vector2d d = es.eigenvectors() * Eigen::Vector2d(axes.x() * std::cos(t), axes.y() * std::sin(t));
      en.push_back(poses[k].position_ned_m.x() + d.x());
      ee.push_back(poses[k].position_ned_m.y() + d.y());
    }
    ellipses.AddLine(ee, en, "#d62728", first ? "2-sigma (north, east)" : "");
    first = false;
  }
  return "<div class=\"plots\">\n" + ellipses.Render(900, 500) + "</div>\n";
}

// The bundle adjustment's reprojection error histogram `h` (0.02 px bins);
// "" when there is none.
std::string ReprojectionHistogramPlot(const nlohmann::json& h) {
  if (!h.is_array() || h.empty()) return "";
  std::vector<double> x, y;
  for (size_t b = 0; b < h.size(); ++b) {
    // Steps: each 0.02 px bin's count; the last bin holds everything beyond 1 px.
    x.push_back(0.02 * b);
    y.push_back(h[b].get<double>());
    x.push_back(0.02 * (b + 1));
    y.push_back(h[b].get<double>());
  }
  SvgPlot plot("Reprojection errors of the bundle adjustment (last bin: 1 px and more)", "error (px)", "observations");
  plot.AddLine(x, y, "#1f77b4", "observations per 0.02 px");
  return "<div class=\"plots\">\n" + plot.Render(900, 300) + "</div>\n";
}

// The pose graph, from the optimize stage's manifest and poses: its factors'
// counts and chi-square per degree of freedom, the error ellipses, the
// reprojection errors.
std::string PoseGraphSection(const OptimizeFiles& optimize) {
  const nlohmann::json m = nlohmann::json::parse(ReadTextFile(optimize.Manifest()));
  std::string html = "<h2>Pose graph</h2>\n<table>\n<tr><th>factor</th><td>count</td><td>chi-square / dof</td></tr>\n";
  for (const auto& f : m["summary"]["factors"]) {
    html += fmt::format("<tr><th>{}</th><td>{}</td><td>{:.3f}</td></tr>\n", Escape(f["type"].get<std::string>()),
                        f["count"].get<int>(), f["chi2"].get<double>() / std::max(1, f["dof"].get<int>()));
  }
  html += "</table>\n";
  html += ErrorEllipsesPlot(ReadPosePriors(optimize.Poses().string()));
  html += ReprojectionHistogramPlot(m["summary"]["reprojection_histogram_px"]);
  return html;
}

// Stages: each stage's manifest summary (without times) and options, for the
// stages that have run (those after optimize once it has).
std::string StagesSection(const Workspace& workspace, const nlohmann::json& ingest_manifest, bool has_odometry,
                          bool has_loops, bool optimized) {
  std::vector<std::pair<std::string, nlohmann::json>> manifests = {{"ingest", ingest_manifest}};
  if (has_odometry) {
    manifests.emplace_back("odometry", nlohmann::json::parse(ReadTextFile(workspace.Odometry().Manifest())));
  }
  if (has_loops) manifests.emplace_back("loops", nlohmann::json::parse(ReadTextFile(workspace.Loops().Manifest())));
  for (const fs::path& m : {workspace.Dense().Manifest(), workspace.Dem().Manifest(), workspace.Ortho().Manifest()}) {
    if (optimized && fs::exists(m))
      manifests.emplace_back(m.parent_path().filename().string(), nlohmann::json::parse(ReadTextFile(m)));
  }
  if (optimized) {
    nlohmann::json m = nlohmann::json::parse(ReadTextFile(workspace.Optimize().Manifest()));
    m["summary"].erase("factors");                    // its own table
    m["summary"].erase("reprojection_histogram_px");  // its own plot
    manifests.emplace_back("optimize", m);
  }
  std::string stages;
  for (const auto& [name, manifest] : manifests) {
    stages += "<h3>" + Escape(name) + "</h3>\n<table>\n";
    for (const auto& [k, v] : manifest["summary"].items()) {
      if (k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0) continue;  // times vary between runs
      stages += Row(k, JsonValueText(v));
    }
    // Wall times stay in the stage manifests: products are byte-identical across reruns.
    stages += "</table>\n<details><summary>options</summary><table>\n";
    for (const auto& [k, v] : manifest["options"].items()) stages += Row(k, JsonValueText(v));
    stages += "</table></details>\n";
  }
  return stages;
}

// Provenance: the seamap version and ingest's inputs (sizes, file counts,
// checksums). Each stage's effective options are in its section; the run
// configuration file also holds the profile and resources, which do not
// change any product, so it is not hashed here.
std::string ProvenanceSection(const nlohmann::json& ingest_manifest) {
  std::string provenance = "<table>\n" + Row("seamap version", SeamapVersion());
  for (const auto& input : ingest_manifest["inputs"]) {
    std::string v = input.contains("bytes") ? fmt::format("{} bytes", input["bytes"].get<uintmax_t>()) : "";
    if (input.contains("files")) v = fmt::format("{} files, ", input["files"].get<uintmax_t>()) + v;
    if (input.contains("fnv1a64")) v += ", fnv1a64 " + input["fnv1a64"].get<std::string>();
    provenance += Row(input["path"].get<std::string>(), v);
  }
  provenance += "</table>\n";
  return provenance;
}

// The product manifest: every file in products/ (hidden ones and the manifest
// itself aside, in path order) with its CRS, size and checksum; returns the
// number of products.
int WriteProductManifest(const ProductFiles& products, const MissionInfo& info) {
  nlohmann::json list = nlohmann::json::array();
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(products.dir)) {
    const std::string rel = fs::relative(e.path(), products.dir).generic_string();
    if (e.is_regular_file() && e.path() != products.Manifest() && rel[0] != '.' &&
        rel.find("/.") == std::string::npos) {
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& p : files) {
    list.push_back({{"path", fs::relative(p, products.dir).generic_string()},
                    {"bytes", fs::file_size(p)},
                    {"fnv1a64", FileChecksum(p)},
                    {"crs", ProductCrs(p, info)}});
  }
  const nlohmann::json manifest = {{"seamap_format", "product_manifest"},
                                   {"format_version", 1},
                                   {"seamap_version", SeamapVersion()},
                                   {"mission", info.name},
                                   {"products", list}};
  WriteFileAtomic(products.Manifest(), manifest.dump(2) + "\n");
  return static_cast<int>(list.size());
}

}  // namespace

const OptionTable& ReportOptions::Table() {
  static const OptionTable table = OptionTable("report", "the QA report (products/report.html) and manifest",
                                               {
                                                   {"reference_dem", &ReportOptions::reference_dem, "", Choices{}, "",
                                                    "reference elevation (GeoTIFF, any CRS; empty: none): the report "
                                                    "maps the DEM's difference to it and gives "
                                                    "its statistics (e.g. a multibeam survey of the same site)"},
                                               })
                                       .CrossCheck(CheckReferenceDem);
  return table;
}

ReportOptions::ReportOptions() { Table().SetDefaults(this); }
bool ReportOptions::Check(std::string* why) const { return Table().Check(*this, why); }

ReportSummary RunReport(const ReportOptions& options, const Workspace& workspace) {
  Timer timer = StartStage("report", options);
  const IngestFiles ingest = workspace.Ingest();
  const ProductFiles products = workspace.Products();
  const MissionInfo info = ReadMissionInfo(ingest.MissionInfo().string());
  const RigFile rig = ReadRigFile(ingest.Rig().string());
  const std::vector<ImagePair> pairs = ReadImageList(ingest.Images().string());
  const std::vector<PosePrior> priors = ReadPosePriors(ingest.PosePriors().string());
  const std::vector<PositionFix> fixes = ReadFixes(ingest.Fixes().string());
  // The optimised trajectory once `seamap optimize` has run, else the navigation's.
  const bool optimized = fs::exists(workspace.Optimize().Manifest()) && fs::exists(products.TrajectoryCsv());
  const std::vector<TrajectoryRow> trajectory =
      ReadTrajectoryCsv((optimized ? products.TrajectoryCsv() : products.TrajectoryNavigationCsv()).string());
  const nlohmann::json ingest_manifest = nlohmann::json::parse(ReadTextFile(ingest.Manifest()));
  const std::vector<PosePrior> navigation = ReadPosePriors(ingest.Navigation().string());
  const nlohmann::json nav_diagnostics = nlohmann::json::parse(ReadTextFile(ingest.NavDiagnostics()));

  const double t0 = pairs.empty() ? 0 : pairs.front().time_s, t1 = pairs.empty() ? 0 : pairs.back().time_s;
  const std::string summary = MissionSection(info, rig, pairs, fixes, trajectory, t0, t1);
  TrajectoryPlots plots = MakeTrajectoryPlots(priors, trajectory, t0, optimized, info.georeferenced);
  // Visual odometry and loop closures, when their stages have run.
  const OdometryFiles odometry = workspace.Odometry();
  const bool has_odometry = fs::exists(odometry.Manifest()) && fs::exists(products.TrajectoryOdometry());
  const std::string odometry_html = has_odometry ? OdometrySection(odometry, products, priors, t0, &plots.plan) : "";
  const bool has_loops = fs::exists(workspace.Loops().Manifest()) && fs::exists(products.Loops());
  std::string loops_html = has_loops ? LoopsSection(products, trajectory, &plots.plan) : "";
  if (optimized) loops_html += PoseGraphSection(workspace.Optimize());
  AddFixes(fixes, &plots.plan);
  const std::string skipped_html = SkippedImagesSection(ReadSkippedPairs(ingest.SkippedImages().string()), &plots.plan);

  const std::string nav_section = NavigationSection(navigation, fixes, nav_diagnostics, t0);
  const std::string stages = StagesSection(workspace, ingest_manifest, has_odometry, has_loops, optimized);
  const std::string provenance = ProvenanceSection(ingest_manifest);

  std::string html = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>seamap report: )" +
                     Escape(info.name) + R"(</title>
<style>
body { font-family: sans-serif; max-width: 1000px; margin: 2em auto; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.5em 0; } th, td { text-align: left; padding: 2px 12px 2px 0; vertical-align: top; overflow-wrap: anywhere; }
th { font-weight: normal; color: #555; } .plots svg { margin: 0.5em 0; border: 1px solid #eee; }
</style></head><body>
<h1>seamap report: )" +
                     Escape(info.name) + R"(</h1>
<h2>Mission</h2>
)" + summary + skipped_html +
                     R"(<h2>Trajectory</h2>
<div class="plots">
)" + plots.plan.Render(900, 640) +
                     plots.sigma.Render(900, 300) + plots.depth.Render(900, 300) + R"(</div>
)" + nav_section + odometry_html +
                     loops_html + DemSection(workspace, options.reference_dem) + MeshSection(workspace) +
                     R"(<h2>Stages</h2>
)" + stages + R"(<h2>Provenance</h2>
)" + provenance + R"(</body></html>
)";
  WriteFileAtomic(products.Report(), html);

  ReportSummary s;
  s.num_products = WriteProductManifest(products, info);
  s.wall_time_s = timer.ElapsedSeconds();
  spdlog::info("wrote {} and {} ({} products)", products.Report().string(), products.Manifest().string(),
               s.num_products);
  return s;
}

}  // namespace seamap
