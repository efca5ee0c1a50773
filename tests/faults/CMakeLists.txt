# Fault tests (issue 8): the four daemons flying in SITL through `tn fly --fault ...` while daemons
# are killed, restarted, stalled, or fed bad input (fault_inject), and the live mission-file
# change. Each case is its own ctest (label "integration", RUN_SERIAL: one flight at a time);
# the guards they rely on are unit-tested in test_fault_guards (label "unit").
if(NOT TARGET tn::transport OR NOT TARGET tn::planner OR NOT TARGET tn)
  return()
endif()

tn_add_gtest(test_fault_guards SOURCES test_guards.cpp DEPS tn::planner tn::transport LABELS unit TIMEOUT 60)

tn_add_executable(fault_inject SOURCES fault_inject.cpp DEPS tn::transport)

if(TARGET tn-driver AND TARGET tn-mapper AND TARGET tn-planner AND TARGET tn-tracker)
  add_executable(test_faults test_faults.cpp)
  target_compile_features(test_faults PRIVATE cxx_std_20)
  target_link_libraries(test_faults PRIVATE tn::sitl GTest::gtest GTest::gtest_main tn_warnings)
  target_include_directories(test_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
  add_dependencies(test_faults tn tn-driver tn-mapper tn-planner tn-tracker fault_inject)
  target_compile_definitions(test_faults PRIVATE TN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TN_TOOL="$<TARGET_FILE:tn>" TN_BIN_DIR="$<TARGET_FILE_DIR:tn-planner>"
                             TN_FAULT_INJECT="$<TARGET_FILE:fault_inject>")
  # One ctest per case, so each passes or fails on its own; bounded, one flight at a time.
  foreach(case IN ITEMS MissionFile.EditMidFlightRedirectsWithoutRestartAndBadEditsAreRejected
                        Faults.PlannerKilledTenTimes Faults.TrackerKilledAndRestarted
                        Faults.MapperKilledAndRestarted Faults.MapperStalledTwoSeconds
                        Faults.BadInputIsDroppedAndCounted)
    string(REGEX REPLACE "[^A-Za-z0-9]" "_" tname "test_fault_${case}")
    add_test(NAME ${tname} COMMAND test_faults --gtest_filter=${case} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(${tname} PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 200)
  endforeach()
endif()
