seamap_add_stage(report
  SRCS report.cc svg_plot.cc
  COMMAND command.cc)
