seamap_add_stage(optimize SRCS optimize.cc PRIVATE_DEPS opencv_imgcodecs)
