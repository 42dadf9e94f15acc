seamap_add_stage(optimize SRCS optimize.cc bridge.cc PRIVATE_DEPS opencv_imgcodecs)
