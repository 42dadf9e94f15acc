# seamap: offline post-mission reconstruction for stereo-equipped survey vehicles.
cmake_minimum_required(VERSION 3.22)
project(seamap VERSION 0.1.0 LANGUAGES C CXX)  # C: PCL's VTK finds MPI_C

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Link only the shared libraries a binary uses: PCL's and VTK's CMake
# targets name some two hundred, and loading them all made every seamap
# start-up take 0.4 s.
add_link_options(LINKER:--as-needed)

option(SEAMAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SEAMAP_WERROR "Treat seamap's own warnings as errors (CI turns it on)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/scripts/cmake /usr/share/cmake/geographiclib)
include(SeamapHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d video)
find_package(GeographicLib REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(GDAL CONFIG REQUIRED)
# PCL: point-cloud I/O (core) and filtering (dense); its headers stay in .cc files.
# (Its config pulls in VTK, which needs MPI for C: hence LANGUAGES C above.)
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search filters features surface)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(stages)
add_subdirectory(pipeline)

# The seamap executable: every stage's subcommand plus `seamap run`.
add_executable(seamap stages/cli/main.cc)
get_property(stage_commands GLOBAL PROPERTY SEAMAP_STAGE_COMMANDS)
target_link_libraries(seamap PRIVATE ${stage_commands} seamap_pipeline_command CLI11::CLI11)
target_compile_options(seamap PRIVATE ${SEAMAP_WARNINGS})

if(SEAMAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
