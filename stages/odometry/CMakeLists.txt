seamap_add_stage(odometry
  SRCS odometry.cc frontend.cc multicam.cc spbm.cc window.cc
  PRIVATE_DEPS opencv_features2d opencv_video)
