seamap_add_stage(mesh
  SRCS mesh.cc texture.cc texture_levelling.cc decimate.cc lod.cc ply_stream.cc points_surface.cc patch_file.cc
  PRIVATE_DEPS OpenMeshCore OpenMeshTools pcl_common pcl_kdtree pcl_search pcl_filters pcl_features pcl_surface)
target_include_directories(seamap_mesh SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
