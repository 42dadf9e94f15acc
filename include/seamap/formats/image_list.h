// work/ingest/images.csv: the stereo pairs of the survey, in time order.
// Preamble "# seamap images v1"; columns index,time_s,left,right (absolute paths).
#pragma once

#include <string>
#include <vector>

namespace seamap {

struct ImagePair {
  int index = 0;
  double time_s = 0.0;
  std::string left;   // absolute path
  std::string right;  // absolute path
};

constexpr int kImageListFormatVersion = 1;
void WriteImageList(const std::vector<ImagePair>& pairs, const std::string& path);
std::vector<ImagePair> ReadImageList(const std::string& path);

}  // namespace seamap
