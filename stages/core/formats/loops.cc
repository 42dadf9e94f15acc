#include <cmath>

#include <fmt/format.h>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/formats/loops.h"

namespace seamap {

void WriteLoopClosures(const std::vector<LoopClosure>& loops, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("loops", kLoopsFormatVersion) << "\n";
  s << "# to_in_from: left camera `to` in the left camera frame of `from`; covariance over (rx ry rz tx ty tz), "
       "rotation perturbed on the left; decision accepted|rejected\n";
  s << "from,to,left_from,left_to,round,source,probability,similarity,matches,inliers,spread,chi2,decision,reason,tx_m,"
       "ty_m,tz_m,qw,qx,qy,qz";
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) s << ",cov_" << i << '_' << j;
  s << '\n';
  for (const LoopClosure& l : loops) {
    for (const std::string* text : {&l.reason, &l.left_from, &l.left_to}) {
      if (text->find(',') != std::string::npos) throw IoError(path, "a field with a comma: " + *text);
    }
    const Rigid3& t = l.to_in_from;
    if (l.source != "footprint" && l.source != "appearance") throw IoError(path, "loop source '" + l.source + "'");
    s << l.from << ',' << l.to << ',' << l.left_from << ',' << l.left_to << ',' << l.round << ',' << l.source << ','
      << (std::isfinite(l.probability) ? FormatFixed(l.probability, 4) : "") << ','
      << (std::isfinite(l.similarity) ? FormatFixed(l.similarity, 4) : "") << ',' << l.matches << ',' << l.inliers << ',' << FormatFixed(l.spread, 4) << ','
      << FormatNumber(l.chi2, 6) << ',' << (l.accepted ? "accepted" : "rejected") << ',' << l.reason;
    for (int k = 0; k < 3; ++k) s << ',' << FormatNumber(t.translation[k]);
    s << ',' << FormatNumber(t.rotation.w()) << ',' << FormatNumber(t.rotation.x()) << ',' << FormatNumber(t.rotation.y())
      << ',' << FormatNumber(t.rotation.z());
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) s << ',' << FormatNumber(l.covariance(i, j));
    s << '\n';
  }
  out.Commit();
}

std::vector<LoopClosure> ReadLoopClosures(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "loops", kLoopsFormatVersion);
  const char* names[] = {"from",   "to",      "left_from", "left_to",  "round",  "probability", "matches",
                         "inliers", "spread", "chi2",      "decision", "reason", "tx_m",        "ty_m",
                         "tz_m",   "qw",      "qx",        "qy",       "qz",     "source",      "similarity"};
  int c[21];
  for (int i = 0; i < 21; ++i) c[i] = csv.RequireColumn(names[i]);
  int cc[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) cc[i][j] = csv.RequireColumn(fmt::format("cov_{}_{}", i, j));
  std::vector<LoopClosure> loops;
  while (csv.Next()) {
    LoopClosure l;
    l.from = static_cast<int>(csv.Integer(c[0]));
    l.to = static_cast<int>(csv.Integer(c[1]));
    if (l.from < 0 || l.to <= l.from) csv.Fail(fmt::format("from {} to {}: expected 0 <= from < to", l.from, l.to));
    l.left_from = csv.String(c[2]);
    l.left_to = csv.String(c[3]);
    l.round = static_cast<int>(csv.Integer(c[4]));
    l.probability = csv.OptionalDouble(c[5]).value_or(NAN);
    l.source = csv.String(c[19]);
    if (l.source != "footprint" && l.source != "appearance") {
      csv.Fail("source '" + l.source + "': expected footprint or appearance");
    }
    l.similarity = csv.OptionalDouble(c[20]).value_or(NAN);
    l.matches = static_cast<int>(csv.Integer(c[6]));
    l.inliers = static_cast<int>(csv.Integer(c[7]));
    l.spread = csv.Double(c[8]);
    l.chi2 = csv.OptionalDouble(c[9]).value_or(NAN);
    const std::string decision = csv.String(c[10]);
    if (decision != "accepted" && decision != "rejected") {
      csv.Fail("decision '" + decision + "': expected accepted or rejected");
    }
    l.accepted = decision == "accepted";
    l.reason = csv.String(c[11]);
    l.to_in_from = Rigid3(Eigen::Quaterniond(csv.Double(c[15]), csv.Double(c[16]), csv.Double(c[17]), csv.Double(c[18])),
                          Eigen::Vector3d(csv.Double(c[12]), csv.Double(c[13]), csv.Double(c[14])));
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) l.covariance(i, j) = l.covariance(j, i) = csv.Double(cc[i][j]);
    loops.push_back(l);
  }
  return loops;
}

}  // namespace seamap
