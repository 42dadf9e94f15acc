seamap_add_stage(ingest
  SRCS image_checks.cc ingest.cc mission_source.cc nav_fusion.cc nav_sensors.cc other_sources.cc
  PRIVATE_DEPS GDAL::GDAL opencv_features2d opencv_video)
