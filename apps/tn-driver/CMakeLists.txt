# tn-driver: the LiDAR/IMU shim; backend `sim` runs tn::sim (DriverCore) paced against the steady clock,
# backend `replay` plays an MCAP recording (tn::record).
if(NOT TARGET tn::sim OR NOT TARGET tn::transport OR NOT TARGET tn::map OR NOT TARGET tn::record)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-driver SOURCES main.cpp
                  DEPS tn::node tn::sim tn::transport tn::map tn::record)
target_include_directories(tn-driver PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
