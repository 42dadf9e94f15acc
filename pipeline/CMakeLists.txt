seamap_add_library(seamap_pipeline SRCS lock.cc run.cc stages.cc DEPS seamap_command seamap_ingest seamap_odometry seamap_loops seamap_optimize seamap_dense seamap_dem seamap_ortho seamap_mesh seamap_report PRIVATE_DEPS yaml-cpp)
target_compile_definitions(seamap_pipeline PRIVATE SEAMAP_PIPELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
seamap_add_library(seamap_pipeline_command SRCS command.cc DEPS seamap_pipeline seamap_command)
