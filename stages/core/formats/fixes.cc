#include "seamap/formats/fixes.h"

#include <cmath>

#include "seamap/core/csv.h"
#include "seamap/core/fs.h"

namespace seamap {

void WriteFixes(const std::vector<PositionFix>& fixes, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("fixes", kFixesFormatVersion) << "\ntime_s,north_m,east_m,depth_m,sigma_h_m,innovation_north_m,innovation_east_m,mahalanobis2,accepted\n";
  for (const PositionFix& f : fixes) {
    s << FormatFixed(f.time_s, 6) << ',' << FormatFixed(f.position_ned_m.x(), 4) << ','
      << FormatFixed(f.position_ned_m.y(), 4) << ',' << FormatFixed(f.position_ned_m.z(), 4) << ','
      << FormatNumber(f.sigma_h_m, 6) << ',' << FormatFixed(f.innovation_ne_m.x(), 4) << ','
      << FormatFixed(f.innovation_ne_m.y(), 4) << ',' << FormatFixed(f.mahalanobis2, 4) << ',' << (f.accepted ? 1 : 0)
      << '\n';
  }
  out.Commit();
}

std::vector<PositionFix> ReadFixes(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "fixes", kFixesFormatVersion);
  const int ct = csv.RequireColumn("time_s"), cn = csv.RequireColumn("north_m"), ce = csv.RequireColumn("east_m"),
            cd = csv.RequireColumn("depth_m"), cs = csv.RequireColumn("sigma_h_m"), ca = csv.RequireColumn("accepted");
  const int cin = csv.RequireColumn("innovation_north_m"), cie = csv.RequireColumn("innovation_east_m"),
            cm = csv.RequireColumn("mahalanobis2");
  std::vector<PositionFix> out;
  while (csv.Next()) {
    PositionFix f;
    f.time_s = csv.Double(ct);
    f.position_ned_m = {csv.Double(cn), csv.Double(ce), csv.OptionalDouble(cd).value_or(std::nan(""))};
    f.sigma_h_m = csv.Double(cs);
    f.accepted = csv.Integer(ca) != 0;
    f.innovation_ne_m = {csv.OptionalDouble(cin).value_or(NAN), csv.OptionalDouble(cie).value_or(NAN)};
    f.mahalanobis2 = csv.OptionalDouble(cm).value_or(NAN);
    out.push_back(f);
  }
  return out;
}

}  // namespace seamap
