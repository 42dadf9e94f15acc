seamap_add_stage(odometry
  SRCS odometry.cc odometry_output.cc frontend.cc multicam.cc spbm.cc window.cc
  PRIVATE_DEPS opencv_features2d opencv_video)
