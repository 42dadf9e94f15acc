seamap_add_stage(simulate
  SRCS render.cc simulate.cc survey.cc terrain.cc
  COMMAND command.cc
  PRIVATE_DEPS yaml-cpp)
