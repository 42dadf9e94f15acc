seamap_add_stage(evaluate
  SRCS dem_metrics.cc evaluate.cc
  COMMAND command.cc)
