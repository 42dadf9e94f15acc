seamap_add_stage(report
  SRCS dem_section.cc report.cc svg_plot.cc
  PRIVATE_DEPS GDAL::GDAL)
