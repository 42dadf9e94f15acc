# Shared test helpers: paths of the built seamap, the source tree, shared data
# and the tiny simulated surveys (without and with a camera ring) that the
# `tiny` fixture makes once per ctest run.
set(SEAMAP_TINY_DIR ${PROJECT_BINARY_DIR}/tests/test_data/tiny)
set(SEAMAP_TINY_RING_DIR ${PROJECT_BINARY_DIR}/tests/test_data/tiny_ring)
add_library(seamap_test_support STATIC support/test_support.cc)
target_include_directories(seamap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(seamap_test_support PUBLIC seamap_core GTest::gtest PRIVATE GDAL::GDAL)
# The tiny survey through the first stages (support/tiny_stages.h).
add_library(seamap_test_stages STATIC support/tiny_stages.cc)
target_link_libraries(seamap_test_stages PUBLIC seamap_test_support seamap_ingest seamap_odometry seamap_loops seamap_optimize)
target_compile_definitions(seamap_test_support PRIVATE
  SEAMAP_BIN_PATH="$<TARGET_FILE:seamap>"
  SEAMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SEAMAP_TINY_DIR="${SEAMAP_TINY_DIR}"
  SEAMAP_TINY_RING_DIR="${SEAMAP_TINY_RING_DIR}"
  SEAMAP_TEST_TMP_DIR="${PROJECT_BINARY_DIR}/tests/test_tmp")

add_test(NAME fixture.simulate_tiny
         COMMAND seamap -q simulate --preset tiny --seed 7 --out ${SEAMAP_TINY_DIR})
set_tests_properties(fixture.simulate_tiny PROPERTIES FIXTURES_SETUP tiny LABELS "stage" TIMEOUT 300)
# The same kind of survey with a five-camera ring (a second setup of the fixture).
add_test(NAME fixture.simulate_tiny_ring
         COMMAND seamap -q simulate --preset tiny --seed 5 --ring-cameras 5 --out ${SEAMAP_TINY_RING_DIR})
set_tests_properties(fixture.simulate_tiny_ring PROPERTIES FIXTURES_SETUP tiny LABELS "stage" TIMEOUT 300)

# No function in stages/ or pipeline/ over 150 lines or nested deeper than 4.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME lint.FunctionSizes COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/function-metrics.py --check)
set_tests_properties(lint.FunctionSizes PROPERTIES LABELS unit)
seamap_add_test(core_test LABEL unit
  SRCS core/camera_test.cc core/csv_test.cc core/formats_test.cc core/geodesy_test.cc core/navigation_test.cc
       core/options_test.cc core/progress_test.cc core/raster_test.cc core/transform_test.cc core/triangulation_test.cc
  DEPS seamap_core)
seamap_add_test(nav_parsers_test LABEL unit SRCS core/nav_parsers_test.cc DEPS seamap_core)
seamap_add_test(nav_logs_realdata_test RUNS_BINARY LABEL realdata SRCS core/nav_logs_realdata_test.cc DEPS seamap_core yaml-cpp)
seamap_add_test(odometry_motion_test LABEL unit SRCS odometry/motion_test.cc odometry/window_test.cc DEPS seamap_odometry Ceres::ceres)
target_include_directories(odometry_motion_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/odometry)
seamap_add_test(odometry_test LABEL stage FIXTURES tiny SRCS odometry/odometry_test.cc DEPS seamap_odometry seamap_ingest)
seamap_add_test(odometry_realdata_test LABEL realdata SRCS odometry/odometry_realdata_test.cc
  DEPS seamap_odometry seamap_ingest seamap_evaluate)
seamap_add_test(pose_graph_test LABEL unit SRCS graph/pose_graph_test.cc DEPS seamap_core)
seamap_add_test(pose_graph_costs_test LABEL unit SRCS graph/pose_graph_costs_test.cc DEPS seamap_core)
seamap_add_test(marginals_test LABEL unit SRCS graph/marginals_test.cc DEPS seamap_core Ceres::ceres)
target_include_directories(pose_graph_costs_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/core)
seamap_add_test(mission_graph_test LABEL unit SRCS graph/mission_graph_test.cc DEPS seamap_loops)
seamap_add_test(loops_test LABEL stage FIXTURES tiny SRCS loops/loops_test.cc
  DEPS seamap_loops seamap_odometry seamap_ingest seamap_evaluate seamap_test_stages OpenMeshCore)
seamap_add_test(disparity_test LABEL unit SRCS dense/disparity_test.cc DEPS seamap_dense)
seamap_add_test(dense_test LABEL stage FIXTURES tiny SRCS dense/dense_test.cc DEPS seamap_dense seamap_test_stages)
seamap_add_test(ortho_test LABEL unit SRCS ortho/ortho_test.cc DEPS seamap_ortho)
seamap_add_test(products_test LABEL integration FIXTURES tiny SRCS integration/products_test.cc
  DEPS seamap_dense seamap_dem seamap_ortho seamap_evaluate seamap_mesh seamap_report seamap_test_stages)
seamap_add_test(dem_test LABEL unit SRCS dem/dem_test.cc DEPS seamap_dem fmt::fmt)
seamap_add_test(mesh_test LABEL unit SRCS mesh/mesh_test.cc DEPS seamap_mesh OpenMeshCore pcl_io)
target_include_directories(mesh_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_include_directories(mesh_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/mesh)
target_include_directories(dem_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/dem)
seamap_add_test(disparity_realdata_test LABEL realdata SRCS dense/disparity_realdata_test.cc DEPS seamap_dense)
seamap_add_test(bench_commands_test RUNS_BINARY LABEL realdata SRCS tools/bench_commands_test.cc
  DEPS seamap_test_support)
seamap_add_test(pose_graph_realdata_test LABEL realdata SRCS graph/pose_graph_realdata_test.cc DEPS seamap_core)
seamap_add_test(bundle_adjustment_test LABEL unit SRCS graph/bundle_adjustment_test.cc DEPS seamap_core)
seamap_add_test(bundle_adjustment_realdata_test LABEL realdata SRCS graph/bundle_adjustment_realdata_test.cc
  DEPS seamap_core)
seamap_add_test(mission_format_test LABEL unit SRCS core/mission_format_test.cc DEPS seamap_core)
seamap_add_test(ingest_test LABEL stage FIXTURES tiny SRCS ingest/ingest_test.cc DEPS seamap_test_stages seamap_report)
seamap_add_test(ingest_corpus_test LABEL stage FIXTURES tiny SRCS ingest/corpus_test.cc DEPS seamap_test_stages)
seamap_add_test(nav_fusion_test LABEL unit SRCS ingest/nav_fusion_test.cc DEPS seamap_ingest)
target_include_directories(nav_fusion_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/ingest)
seamap_add_test(raw_nav_test RUNS_BINARY LABEL stage FIXTURES tiny SRCS ingest/raw_nav_test.cc DEPS seamap_test_stages yaml-cpp)
seamap_add_test(ingest_layouts_test LABEL unit SRCS ingest/layouts_test.cc DEPS seamap_ingest)
seamap_add_test(ingest_realdata_test LABEL realdata SRCS ingest/ingest_realdata_test.cc DEPS seamap_ingest)
seamap_add_test(simulate_test LABEL stage FIXTURES tiny SRCS simulate/simulate_test.cc DEPS seamap_simulate seamap_ingest)
seamap_add_test(evaluate_test LABEL unit SRCS evaluate/evaluate_test.cc DEPS seamap_evaluate)
seamap_add_test(tiny_pipeline_test RUNS_BINARY LABEL integration FIXTURES tiny SRCS integration/tiny_pipeline_test.cc DEPS seamap_core yaml-cpp)
target_include_directories(simulate_test PRIVATE ${PROJECT_SOURCE_DIR}/stages/tools/simulate)
target_link_libraries(simulate_test PRIVATE yaml-cpp)
seamap_add_test(config_test LABEL unit SRCS pipeline/config_test.cc pipeline/registry_test.cc DEPS seamap_pipeline)
seamap_add_test(run_test RUNS_BINARY LABEL integration FIXTURES tiny SRCS integration/run_test.cc DEPS seamap_pipeline TIMEOUT 600)

# A real single-node Slurm cluster (slurm-wlm + munge from install-deps.sh).
add_test(NAME slurm.tiny_survey_matches_local_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:seamap> ${SEAMAP_TINY_DIR}
                 ${PROJECT_BINARY_DIR}/tests/test_tmp/slurm)
set_tests_properties(slurm.tiny_survey_matches_local_run PROPERTIES
  FIXTURES_REQUIRED tiny LABELS "integration" TIMEOUT 600 RUN_SERIAL TRUE)
seamap_add_test(report_test LABEL stage FIXTURES tiny SRCS report/report_test.cc
  DEPS seamap_report seamap_ingest seamap_odometry seamap_optimize seamap_test_stages)
