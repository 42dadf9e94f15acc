# Shared test helpers: paths of the built seamap, the source tree and shared data.
add_library(seamap_test_support STATIC support/test_support.cc)
target_include_directories(seamap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(seamap_test_support PUBLIC seamap_core GTest::gtest)
