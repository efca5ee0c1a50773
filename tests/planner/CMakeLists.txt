tn_add_gtest(test_planner SOURCES test_planner.cpp DEPS tn::planner tn::map LABELS planner TIMEOUT 900)
# Planner cases that do not pass yet (a 3-wall maze seed, the Office query): built and
# runnable with `ctest -L acceptance`, left out of scripts/test.sh until they pass reliably.
tn_add_gtest(test_planner_acceptance SOURCES test_planner.cpp DEPS tn::planner tn::map LABELS acceptance TIMEOUT 900)
target_compile_definitions(test_planner_acceptance PRIVATE TN_ACCEPTANCE=1)
tn_add_gtest(test_plan_cli SOURCES test_plan_cli.cpp DEPS tn::core tn::map LABELS integration TIMEOUT 300)
add_dependencies(test_plan_cli tn)
tn_add_gtest(test_receding SOURCES test_receding.cpp DEPS tn::planner tn::map LABELS planner TIMEOUT 600)
tn_add_gtest(test_bench SOURCES test_bench.cpp DEPS tn::core LABELS integration TIMEOUT 600)
add_dependencies(test_bench tn)
