// Placeholder until the benchmarks land.
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
