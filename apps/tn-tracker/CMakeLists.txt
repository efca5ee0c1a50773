# tn-tracker: Supervisor + MPC (tn::control::TrackerCore) at 100 Hz of the tn clock, over DDS.
if(NOT TARGET tn::control OR NOT TARGET tn::transport)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-tracker SOURCES main.cpp
                  DEPS tn::node tn::control tn::transport)
target_include_directories(tn-tracker PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
