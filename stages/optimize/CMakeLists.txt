seamap_add_stage(optimize
  SRCS bundle_adjustment.cc loops.cc mission_graph.cc optimize.cc pose_graph.cc
  PRIVATE_DEPS opencv_features2d opencv_flann opencv_video)
