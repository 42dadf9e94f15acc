seamap_add_library(seamap_core
  SRCS
    core/acfr.cc
    core/camera.cc
    core/camera_views.cc
    core/csv.cc
    core/dense_cloud.cc
    core/disparity_scores.cc
    core/error.cc
    core/fixes.cc
    core/footprint.cc
    core/fs.cc
    core/geodesy.cc
    core/highpass.cc
    core/image.cc
    core/image_list.cc
    core/logging.cc
    core/loops_file.cc
    core/manifest.cc
    core/mission.cc
    core/mission_info.cc
    core/navigation.cc
    core/nmea.cc
    core/odometry_files.cc
    core/options.cc
    core/pd0.cc
    core/pose_graph_g2o.cc
    core/pose_priors.cc
    core/progress.cc
    core/raster.cc
    core/rig_file.cc
    core/rigid3.cc
    core/rotation.cc
    core/sparse_model.cc
    core/stereo_motion.cc
    core/stereo_rig.cc
    core/thinning.cc
    core/trajectory.cc
    core/triangulation.cc
    core/version.cc
    core/workspace.cc
    core/yaml_file.cc
  DEPS
    Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
    nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE_DEPS
    yaml-cpp GDAL::GDAL ${GeographicLib_LIBRARIES} OpenMeshCore pcl_common pcl_io pcl_filters)
target_include_directories(seamap_core PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_include_directories(seamap_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(seamap_core PRIVATE SEAMAP_VERSION="${PROJECT_VERSION}")

# Shared subcommand helpers (CLI11), linked by every stage's command library.
seamap_add_library(seamap_command SRCS core/command.cc DEPS seamap_core CLI11::CLI11)

add_subdirectory(simulate)
add_subdirectory(ingest)
add_subdirectory(evaluate)
add_subdirectory(report)
add_subdirectory(nav_decode)
add_subdirectory(odometry)
add_subdirectory(optimize)
add_subdirectory(dense)
add_subdirectory(dem)
add_subdirectory(ortho)
add_subdirectory(mesh)
