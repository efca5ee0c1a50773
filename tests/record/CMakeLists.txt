# tn::record (MCAP writer / reader) unit tests, its benchmark, and the recording integration test:
# a short SITL flight recorded by `tn fly --record`, checked by the MCAP project's own TypeScript
# reader and Foxglove's OMG IDL deserializer (js/, npm packages pinned in js/package-lock.json and
# installed by scripts/setup.sh), then replayed into a tn-mapper.
if(NOT TARGET tn::record)
  return()
endif()
tn_add_gtest(test_record_mcap SOURCES test_mcap.cpp DEPS tn::record LABELS unit TIMEOUT 120)
tn_add_bench(bench_record SOURCES bench_record.cpp DEPS tn::record)

if(TARGET tn::transport)
  # The embedded IDL schemas and the raw CDR helpers (in-process, no second participant needed).
  tn_add_gtest(test_record_schemas SOURCES test_schemas.cpp DEPS tn::transport tn::record LABELS unit TIMEOUT 60)
endif()

if(TARGET tn AND TARGET tn-driver AND TARGET tn-mapper AND TARGET tn-planner AND TARGET tn-tracker)
  find_program(TN_NODE NAMES node nodejs)
  tn_add_gtest(test_record_flight
    SOURCES test_record_flight.cpp ${PROJECT_SOURCE_DIR}/tests/transport/test_support.cpp
    DEPS tn::transport tn::record tn::sitl
    LABELS integration
    TIMEOUT 300)
  target_include_directories(test_record_flight PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration
                                                        ${PROJECT_SOURCE_DIR}/tests/transport)
  add_dependencies(test_record_flight tn tn-driver tn-mapper tn-planner tn-tracker)
  target_compile_definitions(test_record_flight PRIVATE TN_TOOL="$<TARGET_FILE:tn>"
                                                        TN_BIN_DIR="$<TARGET_FILE_DIR:tn-driver>"
                                                        TN_NODE="${TN_NODE}"
                                                        TN_MCAP_CHECK="${CMAKE_CURRENT_SOURCE_DIR}/js/check_mcap.cjs")
  set_tests_properties(test_record_flight PROPERTIES RUN_SERIAL TRUE)
endif()
