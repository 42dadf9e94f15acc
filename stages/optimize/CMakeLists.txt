seamap_add_stage(optimize
  SRCS bundle_adjustment.cc pose_graph.cc
  COMMAND command.cc)
