seamap_add_stage(dense
  SRCS dense.cc disparity.cc
  PRIVATE_DEPS pcl_common pcl_filters pcl_kdtree pcl_search)
target_include_directories(seamap_dense SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
