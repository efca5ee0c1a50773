tn_add_gtest(test_verify SOURCES test_verify.cpp DEPS tn::verify LABELS unit)
tn_add_bench(bench_verify SOURCES bench_verify.cpp DEPS tn::verify)
