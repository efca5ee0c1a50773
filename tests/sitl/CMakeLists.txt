# tn::sitl's pure parts (fault schedule, scoring, summary, observation) and its process supervisor
# on /bin/sh children: no daemons, no DDS traffic (label "unit").
if(NOT TARGET tn::sitl)
  return()  # a library left out with TN_EXCLUDE
endif()
find_package(nlohmann_json 3.2 REQUIRED)  # reads the summary back
tn_add_gtest(test_sitl
  SOURCES test_faults.cpp test_score.cpp test_summary.cpp test_process.cpp test_observation.cpp
  DEPS tn::sitl tn::transport nlohmann_json::nlohmann_json
  LABELS unit
  TIMEOUT 60)
