# tn::sitl's process supervisor on /bin/sh children (label "unit").
if(NOT TARGET tn::sitl)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_gtest(test_sitl
  SOURCES test_process.cpp
  DEPS tn::sitl
  LABELS unit
  TIMEOUT 60)
