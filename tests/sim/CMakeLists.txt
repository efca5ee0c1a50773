# tn::sim tests (label unit) and the bench_sim benchmark.
foreach(t quadrotor raycast sensors world_sim)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.cpp)
    tn_add_gtest(test_sim_${t} SOURCES test_${t}.cpp DEPS tn::sim LABELS unit)
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_sim.cpp)
  tn_add_bench(bench_sim SOURCES bench_sim.cpp DEPS tn::sim)
endif()
