seamap_add_stage(mesh
  SRCS mesh.cc texture.cc decimate.cc lod.cc
  COMMAND command.cc
  PRIVATE_DEPS OpenMeshCore OpenMeshTools)
