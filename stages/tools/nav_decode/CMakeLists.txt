seamap_add_stage(nav_decode
  SRCS nav_decode.cc
  COMMAND command.cc)
