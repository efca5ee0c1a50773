tn_add_gtest(test_optim
  SOURCES test_minco.cpp test_flatness.cpp test_lbfgs.cpp test_gradients.cpp test_options.cpp test_slot.cpp
  DEPS tn::optim
  LABELS unit)
# Counts heap allocations with a replaced global operator new: its own binary.
tn_add_gtest(test_optim_alloc
  SOURCES test_alloc.cpp
  DEPS tn::optim
  LABELS unit)
tn_add_bench(bench_optim SOURCES bench_optim.cpp DEPS tn::optim)
