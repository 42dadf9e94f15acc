seamap_add_stage(ingest
  SRCS ingest.cc mission_source.cc nav_fusion.cc nav_sensors.cc other_sources.cc
  COMMAND command.cc
  PRIVATE_DEPS GDAL::GDAL)
