seamap_add_stage(evaluate
  SRCS dem_metrics.cc evaluate.cc mesh_metrics.cc
  COMMAND command.cc
  PRIVATE_DEPS OpenMeshCore)
