#include <fmt/format.h>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/formats/odometry.h"

namespace seamap {

const char* EdgeStatusName(EdgeStatus status) {
  switch (status) {
    case EdgeStatus::kOk: return "ok";
    case EdgeStatus::kFailed: return "failed";
    case EdgeStatus::kInconsistent: return "inconsistent";
  }
  return "?";
}

void WriteOdometryEdges(const std::vector<OdometryEdge>& edges, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("odometry_edges", kOdometryEdgesFormatVersion) << "\n";
  s << "# to_in_from: left camera `to` in the left camera frame of `from`; covariance over (rx ry rz tx ty tz), "
       "rotation perturbed on the left\n";
  s << "from,to,time_from_s,time_to_s,status,reason,method,features,matches,inliers,tx_m,ty_m,tz_m,qw,qx,qy,qz";
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) s << ",cov_" << i << '_' << j;
  s << ",nav_chi2\n";
  for (const OdometryEdge& e : edges) {
    if (e.reason.find(',') != std::string::npos) throw IoError(path, "edge reason with a comma: " + e.reason);
    const Rigid3& t = e.to_in_from;
    s << e.from << ',' << e.to << ',' << FormatFixed(e.time_from_s, 6) << ',' << FormatFixed(e.time_to_s, 6) << ','
      << EdgeStatusName(e.status) << ',' << e.reason << ',' << e.method << ',' << e.features << ',' << e.matches << ','
      << e.inliers;
    for (int k = 0; k < 3; ++k) s << ',' << FormatNumber(t.translation[k]);
    s << ',' << FormatNumber(t.rotation.w()) << ',' << FormatNumber(t.rotation.x()) << ',' << FormatNumber(t.rotation.y())
      << ',' << FormatNumber(t.rotation.z());
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) s << ',' << FormatNumber(e.covariance(i, j));
    s << ',' << FormatNumber(e.nav_chi2) << '\n';
  }
  out.Commit();
}

std::vector<OdometryEdge> ReadOdometryEdges(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "odometry_edges", kOdometryEdgesFormatVersion);
  const char* names[] = {"from", "to", "time_from_s", "time_to_s", "status", "reason", "method", "features", "matches",
                         "inliers", "tx_m", "ty_m", "tz_m", "qw", "qx", "qy", "qz", "nav_chi2"};
  int c[18];
  for (int i = 0; i < 18; ++i) c[i] = csv.RequireColumn(names[i]);
  int cc[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) cc[i][j] = csv.RequireColumn(fmt::format("cov_{}_{}", i, j));
  std::vector<OdometryEdge> edges;
  while (csv.Next()) {
    OdometryEdge e;
    e.from = static_cast<int>(csv.Integer(c[0]));
    e.to = static_cast<int>(csv.Integer(c[1]));
    e.time_from_s = csv.Double(c[2]);
    e.time_to_s = csv.Double(c[3]);
    const std::string status = csv.String(c[4]);
    if (status == "ok") {
      e.status = EdgeStatus::kOk;
    } else if (status == "failed") {
      e.status = EdgeStatus::kFailed;
    } else if (status == "inconsistent") {
      e.status = EdgeStatus::kInconsistent;
    } else {
      csv.Fail("status '" + status + "': expected ok, failed or inconsistent");
    }
    e.reason = csv.String(c[5]);
    e.method = csv.String(c[6]);
    e.features = static_cast<int>(csv.Integer(c[7]));
    e.matches = static_cast<int>(csv.Integer(c[8]));
    e.inliers = static_cast<int>(csv.Integer(c[9]));
    e.to_in_from = Rigid3(Eigen::Quaterniond(csv.Double(c[13]), csv.Double(c[14]), csv.Double(c[15]), csv.Double(c[16])),
                          Eigen::Vector3d(csv.Double(c[10]), csv.Double(c[11]), csv.Double(c[12])));
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) e.covariance(i, j) = e.covariance(j, i) = csv.Double(cc[i][j]);
    e.nav_chi2 = csv.OptionalDouble(c[17]).value_or(NAN);
    edges.push_back(e);
  }
  return edges;
}

void WriteFeatureTracks(const std::vector<TrackObservation>& observations, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("feature_tracks", kFeatureTracksFormatVersion) << "\n";
  s << "track,pair,u_left_px,v_left_px,u_right_px,v_right_px\n";
  for (const TrackObservation& o : observations) {
    s << o.track << ',' << o.pair << ',' << FormatFixed(o.u_left_px, 3) << ',' << FormatFixed(o.v_left_px, 3) << ','
      << FormatFixed(o.u_right_px, 3) << ',' << FormatFixed(o.v_right_px, 3) << '\n';
  }
  out.Commit();
}

std::vector<TrackObservation> ReadFeatureTracks(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "feature_tracks", kFeatureTracksFormatVersion);
  const int ct = csv.RequireColumn("track"), cp = csv.RequireColumn("pair"), cul = csv.RequireColumn("u_left_px"),
            cvl = csv.RequireColumn("v_left_px"), cur = csv.RequireColumn("u_right_px"),
            cvr = csv.RequireColumn("v_right_px");
  std::vector<TrackObservation> out;
  while (csv.Next()) {
    TrackObservation o;
    o.track = csv.Integer(ct);
    o.pair = static_cast<int>(csv.Integer(cp));
    o.u_left_px = csv.Double(cul);
    o.v_left_px = csv.Double(cvl);
    o.u_right_px = csv.Double(cur);
    o.v_right_px = csv.Double(cvr);
    out.push_back(o);
  }
  return out;
}

}  // namespace seamap
