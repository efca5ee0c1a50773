tn_add_gtest(test_planner SOURCES test_planner.cpp DEPS tn::planner tn::map LABELS planner TIMEOUT 900)
tn_add_gtest(test_plan_cli SOURCES test_plan_cli.cpp DEPS tn::core tn::map LABELS integration TIMEOUT 300)
add_dependencies(test_plan_cli tn)
