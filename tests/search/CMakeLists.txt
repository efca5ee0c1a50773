tn_add_gtest(test_astar SOURCES test_astar.cpp DEPS tn::search)
tn_add_gtest(test_astar_alloc SOURCES test_astar_alloc.cpp DEPS tn::search)
tn_add_gtest(test_mr_search SOURCES test_mr_search.cpp DEPS tn::search)
tn_add_bench(bench_search SOURCES bench_search.cpp DEPS tn::search)
