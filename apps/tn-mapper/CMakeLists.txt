# tn-mapper: thin DDS shell (main.cpp) over tn::mapper::MapperCore (libs/mapper, unit-tested there).
if(NOT TARGET tn::mapper OR NOT TARGET tn::transport)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-mapper SOURCES main.cpp ${PROJECT_SOURCE_DIR}/apps/tn/args.cpp
                  DEPS tn::node tn::mapper tn::transport)
target_include_directories(tn-mapper PRIVATE ${PROJECT_SOURCE_DIR}/apps/tn)
