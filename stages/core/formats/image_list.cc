#include "seamap/formats/image_list.h"

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"

namespace seamap {

void WriteImageList(const std::vector<ImagePair>& pairs, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << CsvMagic("images", kImageListFormatVersion)
    << "\nindex,time_s,left,right,mount_x_m,mount_y_m,mount_z_m,mount_qw,mount_qx,mount_qy,mount_qz\n";
  for (const ImagePair& p : pairs) {
    for (const std::string& f : {p.left, p.right}) {
      if (f.find(',') != std::string::npos) throw IoError(path, "cannot list an image path with a comma: " + f);
    }
  }
  for (const ImagePair& p : pairs) {
    s << p.index << ',' << FormatFixed(p.time_s, 6) << ',' << p.left << ',' << p.right;
    if (p.vehicle_from_camera) {
      const Rigid3& m = *p.vehicle_from_camera;
      for (int k = 0; k < 3; ++k) s << ',' << FormatNumber(m.translation[k]);
      s << ',' << FormatNumber(m.rotation.w()) << ',' << FormatNumber(m.rotation.x()) << ','
        << FormatNumber(m.rotation.y()) << ',' << FormatNumber(m.rotation.z());
    } else {
      s << ",,,,,,,";
    }
    s << '\n';
  }
  out.Commit();
}

std::vector<ImagePair> ReadImageList(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "images", kImageListFormatVersion);
  const int ci = csv.RequireColumn("index"), ct = csv.RequireColumn("time_s"), cl = csv.RequireColumn("left"),
            cr = csv.RequireColumn("right");
  const char* kMount[] = {"mount_x_m", "mount_y_m", "mount_z_m", "mount_qw", "mount_qx", "mount_qy", "mount_qz"};
  int cm[7];
  for (int k = 0; k < 7; ++k) cm[k] = csv.RequireColumn(kMount[k]);
  std::vector<ImagePair> pairs;
  while (csv.Next()) {
    ImagePair p;
    p.index = static_cast<int>(csv.Integer(ci));
    p.time_s = csv.Double(ct);
    p.left = csv.String(cl);
    p.right = csv.String(cr);
    if (const auto x = csv.OptionalDouble(cm[0])) {
      double v[7];
      v[0] = *x;
      for (int k = 1; k < 7; ++k) v[k] = csv.Double(cm[k]);
      p.vehicle_from_camera = Rigid3(Eigen::Quaterniond(v[3], v[4], v[5], v[6]), Eigen::Vector3d(v[0], v[1], v[2]));
    }
    if (p.index != static_cast<int>(pairs.size())) csv.Fail("expected index " + std::to_string(pairs.size()));
    pairs.push_back(p);
  }
  return pairs;
}

void WriteRingImageList(const std::vector<RingFrame>& frames, const std::string& path) {
  AtomicFile out(path);
  auto& s = out.stream();
  const size_t n = frames.empty() ? 0 : frames.front().images.size();
  s << CsvMagic("ring_images", kRingImageListFormatVersion) << "\nindex,time_s";
  for (size_t i = 0; i < n; ++i) s << ",cam" << i;
  s << '\n';
  for (const RingFrame& f : frames) {
    if (f.images.size() != n) throw IoError(path, "every ring frame needs the same number of images");
    s << f.index << ',' << FormatFixed(f.time_s, 6);
    for (const std::string& image : f.images) {
      if (image.find(',') != std::string::npos) throw IoError(path, "cannot list an image path with a comma: " + image);
      s << ',' << image;
    }
    s << '\n';
  }
  out.Commit();
}

std::vector<RingFrame> ReadRingImageList(const std::string& path) {
  CsvReader csv(path);
  CheckCsvMagic(csv, "ring_images", kRingImageListFormatVersion);
  const int ci = csv.RequireColumn("index"), ct = csv.RequireColumn("time_s");
  std::vector<int> columns;
  for (size_t i = 0; i + 2 < csv.header().size(); ++i) columns.push_back(csv.RequireColumn("cam" + std::to_string(i)));
  std::vector<RingFrame> frames;
  while (csv.Next()) {
    RingFrame f;
    f.index = static_cast<int>(csv.Integer(ci));
    f.time_s = csv.Double(ct);
    for (int c : columns) f.images.push_back(csv.String(c));
    if (f.index != static_cast<int>(frames.size())) csv.Fail("expected index " + std::to_string(frames.size()));
    frames.push_back(f);
  }
  return frames;
}

}  // namespace seamap
