# One folder per library (unit tests, label "unit", also run under ASan+UBSan) and the
# multi-process integration tests (label "integration"). Benchmarks live beside their tests
# (tn_add_bench) and are not run by ctest.
foreach(dir core record map mapper search corridor trajectory optim verify planner transport sim control node sitl integration)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT dir IN_LIST TN_EXCLUDE)
    add_subdirectory(${dir})
  endif()
endforeach()
# Operating the stack (tn spy, tn mission send, systemd units, Docker image).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ops/CMakeLists.txt)
  add_subdirectory(ops)
endif()
# The `tn` tool's own surface (help, version, option spellings).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/CMakeLists.txt)
  add_subdirectory(cli)
endif()
# Fault tests: daemons killed, stalled, fed bad input mid-flight; live mission-file changes.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/faults/CMakeLists.txt)
  add_subdirectory(faults)
endif()
