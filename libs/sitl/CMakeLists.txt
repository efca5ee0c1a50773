# tn::sitl — `tn fly`'s flight orchestration: the process supervisor (also the integration tests'),
# the fault schedule, the bus observer (over tn::transport; no Fast DDS header here), scoring and
# the summary files. apps/tn/cmd_fly.cpp is its argument handling.
if(NOT TARGET tn::transport OR NOT TARGET tn::planner OR NOT TARGET tn::mapio)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_library(sitl
  SOURCES src/process.cpp src/faults.cpp src/observation.cpp src/observer.cpp src/score.cpp src/offline.cpp
          src/summary.cpp src/flight.cpp
  PUBLIC_DEPS tn::core tn::map tn::trajectory tn::planner
  PRIVATE_DEPS tn::transport tn::mapio)
