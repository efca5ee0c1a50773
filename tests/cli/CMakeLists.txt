# The `tn` tool's surface as a user meets it: --version, `tn help CMD`, one spelling per option,
# files that one command writes for the next.
tn_add_gtest(test_tn_cli SOURCES test_tn_cli.cpp DEPS tn::map tn::planner LABELS integration TIMEOUT 300)
add_dependencies(test_tn_cli tn)
