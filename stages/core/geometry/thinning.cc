#include "seamap/geometry/thinning.h"

#include <algorithm>

#include <pcl/filters/uniform_sampling.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace seamap {

std::vector<int> ThinToVoxels(const std::vector<Eigen::Vector3f>& xyz, const std::vector<int>& which, double voxel) {
  if (which.empty()) return {};
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (const int i : which) lo = lo.cwiseMin(xyz[i]), hi = hi.cwiseMax(xyz[i]);
  const Eigen::Vector3d cells = ((hi - lo).cast<double>() / voxel).array() + 2;
  if (cells.prod() > 1e9) {
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const float middle = 0.5f * (lo[axis] + hi[axis]);
    std::vector<int> low, high;
    for (const int i : which) (xyz[i][axis] < middle ? low : high).push_back(i);
    if (!low.empty() && !high.empty()) {
      std::vector<int> kept = ThinToVoxels(xyz, low, voxel);
      const std::vector<int> more = ThinToVoxels(xyz, high, voxel);
      kept.insert(kept.end(), more.begin(), more.end());
      std::sort(kept.begin(), kept.end());
      return kept;
    }
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->resize(which.size());
  for (size_t i = 0; i < which.size(); ++i) (*cloud)[i].getVector3fMap() = xyz[static_cast<size_t>(which[i])];
  pcl::UniformSampling<pcl::PointXYZ> thin(true);
  thin.setInputCloud(cloud);
  thin.setRadiusSearch(voxel);
  pcl::PointCloud<pcl::PointXYZ> unused;
  thin.filter(unused);
  std::vector<char> removed(which.size(), 0);
  for (const int i : *thin.getRemovedIndices()) removed[static_cast<size_t>(i)] = 1;
  std::vector<int> kept;
  for (size_t i = 0; i < which.size(); ++i) {
    if (!removed[i]) kept.push_back(which[i]);
  }
  return kept;
}

}  // namespace seamap
