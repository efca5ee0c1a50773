# tn-mapper: thin DDS shell (main.cpp) over tn::mapper::MapperNode (libs/mapper, unit-tested there)
# inside a tn::node::App.
if(NOT TARGET tn::mapper OR NOT TARGET tn::transport)
  return()  # a library left out with TN_EXCLUDE
endif()
tn_add_executable(tn-mapper SOURCES main.cpp DEPS tn::node tn::mapper tn::transport)
