# Daemon tests. The cores of tn-driver and tn-tracker in one process (deterministic, label "unit"),
# and the real processes over shared-memory DDS (label "integration", run one at a time).
if(NOT TARGET tn::sim OR NOT TARGET tn::control)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_gtest(test_daemon_cores
  SOURCES test_daemon_cores.cpp
  DEPS tn::sim tn::control
  LABELS unit
  TIMEOUT 120)
# A fresh tracker taking over mid-flight, off its reference (issue 14).
tn_add_gtest(test_tracker_restart
  SOURCES test_tracker_restart.cpp
  DEPS tn::sim tn::control
  LABELS unit
  TIMEOUT 120)
# Counts heap allocations with a replaced global operator new: its own binary.
tn_add_gtest(test_tracker_alloc
  SOURCES test_tracker_alloc.cpp
  DEPS tn::sim tn::control
  LABELS unit
  TIMEOUT 60)

if(TARGET tn-driver AND TARGET tn-tracker)
  tn_add_gtest(test_daemons
    SOURCES test_daemons.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::map tn::trajectory tn::sitl
    LABELS integration
    TIMEOUT 300)
  target_include_directories(test_daemons PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport)
  add_dependencies(test_daemons tn-driver tn-tracker)
  target_compile_definitions(test_daemons PRIVATE TN_DRIVER="$<TARGET_FILE:tn-driver>"
                                                  TN_TRACKER="$<TARGET_FILE:tn-tracker>")
  set_tests_properties(test_daemons PROPERTIES RUN_SERIAL TRUE)
endif()

# The four daemons flying a maze through `tn fly` (recording and replay: tests/record).
if(TARGET tn-driver AND TARGET tn-mapper AND TARGET tn-planner AND TARGET tn-tracker AND TARGET tn)
  tn_add_gtest(test_flight
    SOURCES test_flight.cpp
    DEPS tn::core tn::map tn::sitl
    LABELS integration
    TIMEOUT 900)
  add_dependencies(test_flight tn tn-driver tn-mapper tn-planner tn-tracker)
  target_compile_definitions(test_flight PRIVATE TN_TOOL="$<TARGET_FILE:tn>"
                                                 TN_BIN_DIR="$<TARGET_FILE_DIR:tn-driver>"
                                                 TN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_tests_properties(test_flight PROPERTIES RUN_SERIAL TRUE)
endif()
