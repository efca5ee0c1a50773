# tn-driver: the LiDAR/IMU shim; backend `sim` runs tn::sim (DriverCore, DriverLoop) paced against the
# steady clock, backend `replay` plays an MCAP recording (tn::record); inside a tn::node::App.
if(NOT TARGET tn::sim OR NOT TARGET tn::transport OR NOT TARGET tn::map OR NOT TARGET tn::record)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-driver SOURCES main.cpp replay.cpp DEPS tn::node tn::sim tn::transport tn::map tn::record)
