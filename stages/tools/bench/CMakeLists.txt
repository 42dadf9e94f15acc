# The benchmark subcommands (optimize-graph, bundle-adjust-bal, disparity):
# thin commands over the optimize and dense stage libraries.
seamap_add_library(seamap_bench_command SRCS graph_commands.cc disparity_command.cc
  DEPS seamap_dense seamap_command PRIVATE_DEPS opencv_imgcodecs)
set_property(GLOBAL APPEND PROPERTY SEAMAP_STAGE_COMMANDS seamap_bench_command)
