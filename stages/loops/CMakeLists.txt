seamap_add_stage(loops SRCS loops.cc candidates.cc PRIVATE_DEPS opencv_features2d opencv_flann opencv_video)
