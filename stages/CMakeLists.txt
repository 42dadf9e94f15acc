seamap_add_library(seamap_core
  SRCS
    core/camera/camera.cc
    core/camera/disparity_scores.cc
    core/camera/footprint.cc
    core/camera/highpass.cc
    core/camera/stereo_motion.cc
    core/camera/stereo_rig.cc
    core/camera/triangulation.cc
    core/core/csv.cc
    core/core/error.cc
    core/core/fs.cc
    core/core/image.cc
    core/core/logging.cc
    core/core/options.cc
    core/core/progress.cc
    core/core/version.cc
    core/core/yaml_file.cc
    core/formats/acfr.cc
    core/formats/camera_views.cc
    core/formats/dense_cloud.cc
    core/formats/fixes.cc
    core/formats/image_list.cc
    core/formats/loops.cc
    core/formats/manifest.cc
    core/formats/mission.cc
    core/formats/mission_info.cc
    core/formats/odometry.cc
    core/formats/pose_graph.cc
    core/formats/pose_priors.cc
    core/formats/rig.cc
    core/formats/sparse_model.cc
    core/formats/trajectory.cc
    core/formats/workspace.cc
    core/geo/geodesy.cc
    core/geo/raster.cc
    core/geometry/rigid3.cc
    core/geometry/rotation.cc
    core/geometry/thinning.cc
    core/graph/bundle_adjustment.cc
    core/graph/marginals.cc
    core/graph/mission_graph.cc
    core/graph/mission_graph_points.cc
    core/graph/mission_graph_poses.cc
    core/graph/pose_graph.cc
    core/nav/limits.cc
    core/nav/navigation.cc
    core/nav/nmea.cc
    core/nav/pd0.cc
  DEPS
    Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
    nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE_DEPS
    yaml-cpp GDAL::GDAL ${GeographicLib_LIBRARIES} OpenMeshCore pcl_common pcl_io pcl_filters SuiteSparse::CHOLMOD)
# stages/core/ mirrors include/seamap/ module by module; its private headers
# are included as "core/<name>.h".
target_include_directories(seamap_core PRIVATE ${GeographicLib_INCLUDE_DIRS} ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_include_directories(seamap_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(seamap_core PRIVATE SEAMAP_VERSION="${PROJECT_VERSION}")

# Shared subcommand helpers (CLI11), linked by every stage's command library.
seamap_add_library(seamap_command SRCS core/core/command.cc DEPS seamap_core CLI11::CLI11)

# The pipeline's stages (their subcommands: pipeline/stages.cc).
add_subdirectory(ingest)
add_subdirectory(odometry)
add_subdirectory(loops)
add_subdirectory(optimize)
add_subdirectory(dense)
add_subdirectory(dem)
add_subdirectory(ortho)
add_subdirectory(mesh)
add_subdirectory(report)
# The tools that are not stages: the simulator, the evaluation against ground
# truth, the navigation decoder and the benchmark subcommands.
add_subdirectory(tools/simulate)
add_subdirectory(tools/evaluate)
add_subdirectory(tools/nav_decode)
add_subdirectory(tools/bench)
