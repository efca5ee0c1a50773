# The exact-mesh contact check of every plan uses tn::sim's ellipsoid-mesh test.
if(NOT TARGET tn::sim)
  return()  # left out with TN_EXCLUDE
endif()
tn_add_gtest(test_planner SOURCES test_planner.cpp DEPS tn::planner tn::map tn::sim LABELS planner TIMEOUT 900)
# Held-out seeds (10-wall mazes 100-109): `ctest -L acceptance` (not in scripts/test.sh: the
# issue's acceptance run, not a regression test).
tn_add_gtest(test_planner_acceptance SOURCES test_planner.cpp DEPS tn::planner tn::map tn::sim LABELS acceptance TIMEOUT 900)
target_compile_definitions(test_planner_acceptance PRIVATE TN_ACCEPTANCE=1)
tn_add_gtest(test_plan_cli SOURCES test_plan_cli.cpp DEPS tn::core tn::map LABELS integration TIMEOUT 300)
add_dependencies(test_plan_cli tn)
tn_add_gtest(test_receding SOURCES test_receding.cpp DEPS tn::planner tn::map LABELS planner TIMEOUT 600)
target_include_directories(test_receding PRIVATE ${PROJECT_SOURCE_DIR}/libs/planner/src)
tn_add_gtest(test_bench SOURCES test_bench.cpp DEPS tn::core LABELS integration TIMEOUT 600)
add_dependencies(test_bench tn)
tn_add_gtest(test_baselines SOURCES test_baselines.cpp DEPS tn::planner tn::map tn::sim LABELS planner TIMEOUT 900)
