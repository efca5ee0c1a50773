tn_add_gtest(test_corridor SOURCES test_corridor.cpp DEPS tn::corridor)
tn_add_gtest(test_lp SOURCES test_lp.cpp DEPS tn::corridor)
tn_add_bench(bench_corridor SOURCES bench_corridor.cpp DEPS tn::corridor)
