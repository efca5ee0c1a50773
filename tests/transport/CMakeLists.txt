# tn::transport tests. In-process ones are "unit"; the two-process ones start `tn dds ...`
# children and are "integration". All use config/dds/threadneedle-shm.xml (shared memory only)
# and a domain id derived from the test's pid so parallel runs do not cross.
tn_add_gtest(test_transport_unit
  SOURCES test_trajectory_msg.cpp test_profiles.cpp test_pubsub.cpp test_shutdown.cpp test_validate.cpp test_support.cpp
          test_shm_files.cpp
  DEPS tn::transport
  LABELS unit
  TIMEOUT 120)
# The production profile file, checked against the same QoS table in its own process (Fast DDS
# profile names are process-wide, so the two files cannot be loaded into one process).
tn_add_gtest(test_transport_profile_prod
  SOURCES test_profile_prod.cpp test_support.cpp
  DEPS tn::transport
  LABELS unit
  TIMEOUT 60)
# The domain: the default (not 0), a profile's <domainId>, $TN_DDS_DOMAIN; forked children, one
# profile file each.
tn_add_gtest(test_transport_domain
  SOURCES test_domain.cpp test_support.cpp
  DEPS tn::transport
  LABELS unit
  TIMEOUT 60)
tn_add_gtest(test_transport_processes
  SOURCES test_processes.cpp test_support.cpp
  DEPS tn::transport tn::sitl
  LABELS integration
  TIMEOUT 180)
# The children are the `tn` tool itself (the demo's code path).
add_dependencies(test_transport_processes tn)
target_include_directories(test_transport_processes PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
target_compile_definitions(test_transport_processes PRIVATE TN_TOOL="$<TARGET_FILE:tn>")
