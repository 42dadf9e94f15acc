# One-line helpers for seamap targets (see ../shared/docs/style.md, "Build").

set(SEAMAP_WARNINGS -Wall -Wextra -Wno-unused-parameter)
if(SEAMAP_WERROR)
  # GCC 12 flags OpenMesh's property vectors (inlined from its headers into
  # mesh.cc and the mesh tests) as maybe-uninitialized: a false positive in
  # third-party code, kept visible but not fatal.
  list(APPEND SEAMAP_WARNINGS -Werror -Wno-error=maybe-uninitialized)
endif()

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

# seamap_add_test(NAME SRCS <files> DEPS <targets> LABEL <label> [FIXTURES <fixtures>] [TIMEOUT s] [RUNS_BINARY])
# One label per test executable (unit, stage, integration, realdata). Its
# tests are named <folder>.<Suite>.<Test>, the folder of its first source.
# Only a test that runs the seamap executable (RUNS_BINARY), or needs a
# fixture made by it, waits for the executable to be built.
function(seamap_add_test name)
  cmake_parse_arguments(ARG "RUNS_BINARY" "TIMEOUT;LABEL" "SRCS;DEPS;FIXTURES" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} seamap_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${SEAMAP_WARNINGS})
  if(ARG_RUNS_BINARY OR ARG_FIXTURES)
    add_dependencies(${name} seamap)
  endif()
  set(props LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT})
  if(ARG_FIXTURES)
    list(APPEND props FIXTURES_REQUIRED ${ARG_FIXTURES})
  endif()
  list(GET ARG_SRCS 0 first)
  get_filename_component(folder ${first} DIRECTORY)
  gtest_discover_tests(${name} PROPERTIES ${props} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${folder}."
                       WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
endfunction()
