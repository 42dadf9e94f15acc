#include "seamap/formats/image_list.h"

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {

void WriteImageList(const std::vector<ImagePair>& pairs, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("images", kImageListFormatVersion) << "\nindex,time_s,left,right\n";
  for (const ImagePair& p : pairs) {
    for (const std::string& f : {p.left, p.right}) {
      if (f.find(',') != std::string::npos) throw IoError(path, "cannot list an image path with a comma: " + f);
    }
  }
  for (const ImagePair& p : pairs) s << p.index << ',' << FormatFixed(p.time_s, 6) << ',' << p.left << ',' << p.right << '\n';
  out.Commit();
}

std::vector<ImagePair> ReadImageList(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "images", kImageListFormatVersion);
  const int ci = csv.RequireColumn("index"), ct = csv.RequireColumn("time_s"), cl = csv.RequireColumn("left"),
            cr = csv.RequireColumn("right");
  std::vector<ImagePair> pairs;
  while (csv.Next()) {
    ImagePair p;
    p.index = static_cast<int>(csv.Integer(ci));
    p.time_s = csv.Double(ct);
    p.left = csv.String(cl);
    p.right = csv.String(cr);
    if (p.index != static_cast<int>(pairs.size())) csv.Fail("expected index " + std::to_string(pairs.size()));
    pairs.push_back(p);
  }
  return pairs;
}

}  // namespace seamap
