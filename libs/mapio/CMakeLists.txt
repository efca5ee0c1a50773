# tn::mapio — point-cloud files through PCL (PCD in every encoding; .pcd/.stl obstacle sources) for
# the tn tools and tests. The only library that links PCL: the daemons must not (tests/ops/daemon_libs.sh).
tn_add_library(mapio
  SOURCES src/pcd_read.cpp
  PUBLIC_DEPS tn::map tn::core
  PRIVATE_DEPS ${PCL_LIBRARIES})
target_include_directories(tn_mapio SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tn_mapio PRIVATE ${PCL_DEFINITIONS})
