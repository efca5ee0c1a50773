# tn::mapper's core alone (unit), and the tn-mapper daemon over DDS (integration).
tn_add_gtest(test_mapper_core SOURCES test_mapper_core.cpp DEPS tn::mapper LABELS unit)
if(TARGET tn-mapper)
  tn_add_gtest(test_mapper_dds SOURCES test_mapper_dds.cpp DEPS tn::transport LABELS integration TIMEOUT 60)
  add_dependencies(test_mapper_dds tn-mapper)
endif()
