# One-line helpers for seamap targets (see ../shared/docs/style.md, "Build").

set(SEAMAP_WARNINGS -Wall -Wextra -Wno-unused-parameter)

# seamap_add_library(NAME SRCS <files> [DEPS <targets>] [PRIVATE_DEPS <targets>])
function(seamap_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_options(${name} PRIVATE ${SEAMAP_WARNINGS})
endfunction()

# seamap_add_stage(NAME SRCS <files> [COMMAND <command.cc>] [PRIVATE_DEPS <targets>])
# Builds seamap_<name> (the library, over seamap_core only). A pipeline
# stage's subcommand comes from the stage registry (pipeline/stages.cc); a
# tool's (COMMAND) is seamap_<name>_command (its subcommands, CLI11).
function(seamap_add_stage name)
  cmake_parse_arguments(ARG "" "COMMAND" "SRCS;PRIVATE_DEPS" ${ARGN})
  seamap_add_library(seamap_${name} SRCS ${ARG_SRCS} DEPS seamap_core PRIVATE_DEPS ${ARG_PRIVATE_DEPS})
  if(ARG_COMMAND)
    seamap_add_library(seamap_${name}_command SRCS ${ARG_COMMAND}
                       DEPS seamap_${name} seamap_command)
    set_property(GLOBAL APPEND PROPERTY SEAMAP_STAGE_COMMANDS seamap_${name}_command)
  endif()
endfunction()

# seamap_add_test(NAME SRCS <files> DEPS <targets> LABEL <label> [FIXTURES <fixtures>] [TIMEOUT s])
# One label per test executable (unit, stage, integration, realdata).
function(seamap_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;LABEL" "SRCS;DEPS;FIXTURES" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} seamap_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${SEAMAP_WARNINGS})
  add_dependencies(${name} seamap)
  set(props LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT})
  if(ARG_FIXTURES)
    list(APPEND props FIXTURES_REQUIRED ${ARG_FIXTURES})
  endif()
  gtest_discover_tests(${name} PROPERTIES ${props} DISCOVERY_TIMEOUT 60
                       WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
endfunction()
