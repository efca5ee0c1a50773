# tn-mapper: thin DDS shell (main.cpp) over a transport-free core (mapper_core.*, unit-tested).
add_library(tn_mapper_core STATIC mapper_core.cpp)
target_include_directories(tn_mapper_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(tn_mapper_core PUBLIC cxx_std_20)
target_link_libraries(tn_mapper_core PUBLIC tn::map tn::core PRIVATE tn_warnings tn_sanitize)

if(TARGET tn_transport)
tn_add_executable(tn-mapper SOURCES main.cpp ${PROJECT_SOURCE_DIR}/apps/tn/args.cpp
                  DEPS tn_mapper_core tn::transport)
target_include_directories(tn-mapper PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
if(TARGET PkgConfig::SYSTEMD)  # sd_notify READY / WATCHDOG / STOPPING
  target_link_libraries(tn-mapper PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(tn-mapper PRIVATE TN_HAVE_SYSTEMD=1)
endif()
endif()

if(TN_BUILD_TESTS)
  tn_add_gtest(test_mapper_core SOURCES test_mapper_core.cpp DEPS tn_mapper_core LABELS unit)
endif()
if(TN_BUILD_TESTS AND TARGET tn-mapper)
  tn_add_gtest(test_mapper_dds SOURCES test_mapper_dds.cpp DEPS tn::transport LABELS integration TIMEOUT 60)
  add_dependencies(test_mapper_dds tn-mapper)
endif()
