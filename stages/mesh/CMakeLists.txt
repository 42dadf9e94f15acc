seamap_add_stage(mesh
  SRCS mesh.cc texture.cc
  COMMAND command.cc
  PRIVATE_DEPS OpenMeshCore OpenMeshTools pcl_common pcl_io)
target_include_directories(seamap_mesh SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
