seamap_add_stage(evaluate
  SRCS evaluate.cc
  COMMAND command.cc)
