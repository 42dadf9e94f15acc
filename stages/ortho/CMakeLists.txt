seamap_add_stage(ortho
  SRCS ortho.cc)
