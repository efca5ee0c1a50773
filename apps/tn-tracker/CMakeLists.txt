# tn-tracker: Supervisor + MPC (tn::control::TrackerNode) at 100 Hz of the tn clock, over DDS, inside a
# tn::node::App.
if(NOT TARGET tn::control OR NOT TARGET tn::transport)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-tracker SOURCES main.cpp DEPS tn::node tn::control tn::transport)
