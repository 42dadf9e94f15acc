#include "seamap/formats/image_list.h"

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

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

namespace {
std::string SkippedMagic() { return fmt::format("seamap skipped_images v{}", kSkippedImagesFormatVersion); }
}  // namespace

void WriteSkippedPairs(const std::vector<SkippedPair>& skipped, const std::string& path) {
  nlohmann::json list = nlohmann::json::array();
  for (const SkippedPair& p : skipped) {
    nlohmann::json j = {{"source", p.source}, {"line", p.line},     {"time_s", p.time_s}, {"image", p.image},
                        {"why", p.why},       {"north_m", nullptr}, {"east_m", nullptr}, {"left", p.left}};
    if (p.north_east_m) {
      j["north_m"] = p.north_east_m->x();
      j["east_m"] = p.north_east_m->y();
    }
    list.push_back(std::move(j));
  }
  WriteFileAtomic(path, nlohmann::json{{"format", SkippedMagic()}, {"skipped", list}}.dump(2) + "\n");
}

std::vector<SkippedPair> ReadSkippedPairs(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadTextFile(path));
    if (j.value("format", "") != SkippedMagic())
      throw InputError(path, 0, "expected \"format\": \"" + SkippedMagic() + "\"");
    std::vector<SkippedPair> out;
    for (const nlohmann::json& k : j.at("skipped")) {
      SkippedPair p;
      p.source = k.at("source").get<std::string>();
      p.line = k.at("line").get<long>();
      p.time_s = k.at("time_s").get<double>();
      p.image = k.at("image").get<std::string>();
      p.why = k.at("why").get<std::string>();
      p.left = k.at("left").get<std::string>();
      if (!k.at("north_m").is_null())
        p.north_east_m = Eigen::Vector2d(k.at("north_m").get<double>(), k.at("east_m").get<double>());
      out.push_back(std::move(p));
    }
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("not a skipped-images file: ") + e.what());
  }
}

}  // namespace seamap
