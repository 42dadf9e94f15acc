seamap_add_stage(dense
  SRCS disparity.cc
  COMMAND command.cc)
