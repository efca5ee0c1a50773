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

tn_add_gtest(test_ops_spy
  SOURCES test_spy.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
  DEPS tn::transport tn::sitl yaml-cpp
  LABELS integration
  TIMEOUT 120)
target_include_directories(test_ops_spy PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport
                                                ${PROJECT_SOURCE_DIR}/tests/integration)
add_dependencies(test_ops_spy tn ops_probe_pub)
target_compile_definitions(test_ops_spy PRIVATE TN_TOOL="$<TARGET_FILE:tn>"
                                                TN_PROBE_PUB="$<TARGET_FILE:ops_probe_pub>")
set_tests_properties(test_ops_spy PROPERTIES RUN_SERIAL TRUE)

tn_add_gtest(test_ops_mission
  SOURCES test_mission.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
  DEPS tn::transport tn::sitl yaml-cpp
  LABELS integration
  TIMEOUT 120)
target_include_directories(test_ops_mission PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport
                                                    ${PROJECT_SOURCE_DIR}/tests/integration)
add_dependencies(test_ops_mission tn)
target_compile_definitions(test_ops_mission PRIVATE TN_TOOL="$<TARGET_FILE:tn>")
set_tests_properties(test_ops_mission PROPERTIES RUN_SERIAL TRUE)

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
  tn_add_gtest(test_ops_notify
    SOURCES test_notify.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::sitl
    LABELS integration
    TIMEOUT 180)
  target_include_directories(test_ops_notify PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport
                                                     ${PROJECT_SOURCE_DIR}/tests/integration)
  add_dependencies(test_ops_notify tn-driver tn-mapper tn-planner tn-tracker)
  target_compile_definitions(test_ops_notify PRIVATE TN_DRIVER="$<TARGET_FILE:tn-driver>"
                             TN_MAPPER="$<TARGET_FILE:tn-mapper>" TN_PLANNER="$<TARGET_FILE:tn-planner>"
                             TN_TRACKER="$<TARGET_FILE:tn-tracker>")
  set_tests_properties(test_ops_notify PROPERTIES RUN_SERIAL TRUE)

  # DDS Security: real daemons with scripts/make_certs.sh credentials against sec_probe attackers,
  # the spy identity, a secure tn fly.
  tn_add_executable(ops_sec_probe SOURCES sec_probe.cpp DEPS tn::transport)
  tn_add_gtest(test_ops_dds_security
    SOURCES test_dds_security.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::sitl
    LABELS integration
    TIMEOUT 400)
  target_include_directories(test_ops_dds_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport
                                                           ${PROJECT_SOURCE_DIR}/tests/integration)
  add_dependencies(test_ops_dds_security tn tn-driver tn-mapper tn-planner tn-tracker ops_sec_probe)
  target_compile_definitions(test_ops_dds_security PRIVATE TN_TOOL="$<TARGET_FILE:tn>" TN_DRIVER="$<TARGET_FILE:tn-driver>"
                             TN_PLANNER="$<TARGET_FILE:tn-planner>" TN_TRACKER="$<TARGET_FILE:tn-tracker>"
                             TN_SEC_PROBE="$<TARGET_FILE:ops_sec_probe>")
  set_tests_properties(test_ops_dds_security PROPERTIES RUN_SERIAL TRUE)

  # tn-planner's watchdog while a (5 s, debug-delayed) plan runs; the test plays clock, odometry, map.
  tn_add_gtest(test_ops_planner_watchdog
    SOURCES test_planner_watchdog.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::sitl
    LABELS integration
    TIMEOUT 180)
  target_include_directories(test_ops_planner_watchdog PRIVATE ${PROJECT_SOURCE_DIR}/tests/transport
                                                               ${PROJECT_SOURCE_DIR}/tests/integration)
  add_dependencies(test_ops_planner_watchdog tn-planner)
  target_compile_definitions(test_ops_planner_watchdog PRIVATE TN_PLANNER="$<TARGET_FILE:tn-planner>")
  set_tests_properties(test_ops_planner_watchdog PROPERTIES RUN_SERIAL TRUE)
endif()

# docker/Dockerfile, checked statically (no Docker engine on these machines).
add_test(NAME test_ops_dockerfile COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_dockerfile.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(test_ops_dockerfile PROPERTIES LABELS ops TIMEOUT 30)
