seamap_add_stage(optimize
  SRCS pose_graph.cc
  COMMAND command.cc)
