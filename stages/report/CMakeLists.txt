seamap_add_stage(report
  SRCS dem_section.cc report.cc svg_plot.cc
  COMMAND command.cc
  PRIVATE_DEPS GDAL::GDAL)
