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
# The end-to-end check with the independent verifier, once libs/verify exists.
if(TARGET tn::verify)
  tn_add_gtest(test_optim_verify
    SOURCES test_verify_slot.cpp
    DEPS tn::optim tn::verify tn::map
    LABELS unit)
endif()
