seamap_add_stage(mesh
  SRCS mesh.cc
  COMMAND command.cc
  PRIVATE_DEPS OpenMeshCore OpenMeshTools)
