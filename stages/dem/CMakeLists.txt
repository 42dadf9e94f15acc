seamap_add_stage(dem
  SRCS dem.cc grid.cc grid_filters.cc)
