# Operating the stack: `tn spy`, `tn mission send`, the systemd units and the Docker image.
# Integration tests start real processes (label "integration", run one at a time); the file checks
# (units, Dockerfile) are "unit".
if(NOT TARGET tn::transport OR NOT TARGET tn)
  return()  # a library left out with TN_EXCLUDE
endif()

# A message type only these tests know (tn is not compiled against it): generated here.
set(TN_OPS_GEN_ROOT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${TN_OPS_GEN_ROOT}/tn_test)
set(TN_OPS_GEN ${TN_OPS_GEN_ROOT}/tn_test/SpyProbe.cxx ${TN_OPS_GEN_ROOT}/tn_test/SpyProbePubSubTypes.cxx
               ${TN_OPS_GEN_ROOT}/tn_test/SpyProbeTypeObject.cxx)
add_custom_command(
  OUTPUT ${TN_OPS_GEN}
  COMMAND ${TN_FASTDDSGEN} -cs -replace -typeobject -d ${TN_OPS_GEN_ROOT}/tn_test
          ${CMAKE_CURRENT_SOURCE_DIR}/idl/SpyProbe.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/idl/SpyProbe.idl
  COMMENT "fastddsgen: tests/ops/idl/SpyProbe.idl (test-only type)"
  VERBATIM)
add_library(tn_ops_probe_msgs STATIC ${TN_OPS_GEN})
target_include_directories(tn_ops_probe_msgs SYSTEM PUBLIC ${TN_OPS_GEN_ROOT})
target_link_libraries(tn_ops_probe_msgs PUBLIC fastcdr fastrtps)
target_compile_options(tn_ops_probe_msgs PRIVATE -w)
tn_add_executable(ops_probe_pub SOURCES probe_pub.cpp DEPS tn::transport tn_ops_probe_msgs)

tn_add_gtest(test_ops_file_watch SOURCES test_file_watch.cpp DEPS tn::core LABELS unit TIMEOUT 60)

tn_add_gtest(test_ops_spy_unit SOURCES test_spy_unit.cpp DEPS tn::transport LABELS unit TIMEOUT 30)

# A multi-process test on the bus (label integration, run alone) with tests/transport's
# test_support.cpp and tests/integration's headers. PROGRAMS: MACRO=target pairs, each target
# built first and its path compiled in as the string MACRO; BUILDS: more targets built first.
function(tn_ops_process_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;PROGRAMS;BUILDS" ${ARGN})
  tn_add_gtest(${name}
    SOURCES ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::sitl ${ARG_DEPS}
    LABELS integration
    TIMEOUT ${ARG_TIMEOUT})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport ${PROJECT_SOURCE_DIR}/tests/integration)
  foreach(program ${ARG_PROGRAMS})
    string(REPLACE "=" ";" macro_target ${program})
    list(GET macro_target 0 macro)
    list(GET macro_target 1 target)
    add_dependencies(${name} ${target})
    target_compile_definitions(${name} PRIVATE "${macro}=\"$<TARGET_FILE:${target}>\"")
  endforeach()
  if(ARG_BUILDS)
    add_dependencies(${name} ${ARG_BUILDS})
  endif()
  set_tests_properties(${name} PROPERTIES RUN_SERIAL TRUE)
endfunction()

tn_ops_process_test(test_ops_spy SOURCES test_spy.cpp DEPS yaml-cpp TIMEOUT 120
                    PROGRAMS TN_TOOL=tn TN_PROBE_PUB=ops_probe_pub)
tn_ops_process_test(test_ops_mission SOURCES test_mission.cpp DEPS yaml-cpp TIMEOUT 120 PROGRAMS TN_TOOL=tn)

# systemd units (config/systemd): `systemd-analyze verify` with the paths pointing into this build.
if(TARGET tn-driver AND TARGET tn-mapper AND TARGET tn-planner AND TARGET tn-tracker)
  add_test(NAME test_ops_systemd_units
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_units.sh ${PROJECT_SOURCE_DIR}/config/systemd
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_ops_systemd_units PROPERTIES LABELS ops TIMEOUT 60)
  # Their sandbox: `systemd-analyze security --offline=true` exposure <= 2.0 per service, real time
  # and Fast DDS shared memory kept (skipped, exit 77, only without systemd-analyze).
  add_test(NAME test_ops_unit_security
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/unit_security.sh ${PROJECT_SOURCE_DIR}/config/systemd 2.0)
  set_tests_properties(test_ops_unit_security PROPERTIES LABELS ops TIMEOUT 60 SKIP_RETURN_CODE 77)

  # The daemons link no PCL/VTK/Boost (ldd), `tn` does (the control).
  add_test(NAME test_ops_daemon_libs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_libs.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(test_ops_daemon_libs PROPERTIES LABELS ops TIMEOUT 60)

  # install() into a staging root and the Debian package (cpack, dpkg-deb --info/--contents).
  add_test(NAME test_ops_package COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_ops_package PROPERTIES LABELS ops TIMEOUT 300 RUN_SERIAL TRUE)

  # Syslog priority prefixes for journald when $JOURNAL_STREAM names stderr (a real tn-mapper).
  add_test(NAME test_ops_journal_priority
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/journal_priority.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_ops_journal_priority PROPERTIES LABELS integration TIMEOUT 60 RUN_SERIAL TRUE)

  # sd_notify READY / WATCHDOG (and the SIGUSR2 stall) against a NOTIFY_SOCKET the test owns.
  tn_ops_process_test(test_ops_notify SOURCES test_notify.cpp TIMEOUT 180
                      PROGRAMS TN_DRIVER=tn-driver TN_MAPPER=tn-mapper TN_PLANNER=tn-planner TN_TRACKER=tn-tracker)

  # DDS Security: real daemons with scripts/make_certs.sh credentials against sec_probe attackers,
  # the spy identity, a secure tn fly.
  tn_add_executable(ops_sec_probe SOURCES sec_probe.cpp DEPS tn::transport)
  tn_ops_process_test(test_ops_dds_security SOURCES test_dds_security.cpp TIMEOUT 400
                      PROGRAMS TN_TOOL=tn TN_DRIVER=tn-driver TN_PLANNER=tn-planner TN_TRACKER=tn-tracker
                               TN_SEC_PROBE=ops_sec_probe BUILDS tn-mapper)

  # tn-planner's watchdog while a (5 s, debug-delayed) plan runs; the test plays clock, odometry, map.
  tn_ops_process_test(test_ops_planner_watchdog SOURCES test_planner_watchdog.cpp TIMEOUT 180
                      PROGRAMS TN_PLANNER=tn-planner)
endif()

# docker/Dockerfile, checked statically (no Docker engine on these machines).
add_test(NAME test_ops_dockerfile COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_dockerfile.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(test_ops_dockerfile PROPERTIES LABELS ops TIMEOUT 30)
