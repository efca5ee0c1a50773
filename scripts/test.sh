#!/usr/bin/env bash
# Setup (packages + Release build), then every test under ctest, then the unit tests once more
# in an AddressSanitizer + UndefinedBehaviorSanitizer build (build-asan/). Non-zero on any failure.
#   TN_SKIP_ASAN=1  skip the sanitizer pass (local iterations only; CI always runs it)
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
start=$(date +%s)

./scripts/setup.sh

echo "test: ctest in build/"
# Integration tests start real processes and are marked RUN_SERIAL; unit tests run two at a time.
(cd build && ctest --output-on-failure -j2 --timeout 600 -LE acceptance)

if [ "${TN_SKIP_ASAN:-0}" != "1" ]; then
  echo "test: unit tests under ASan + UBSan in build-asan/"
  # -O1 -g1 (line tables: symbolised stack traces) compiles about twice as fast as RelWithDebInfo's
  # -O2 -g under the sanitizers (the stage took 32 min of a 48-min CI run at 83a47ce). Warnings are
  # enforced by the Release build above (-Werror in CI); other optimisation levels warn differently.
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTN_SANITIZE=address,undefined \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    -DTN_BUILD_BENCHMARKS=OFF -DTN_WERROR=OFF >/dev/null
  # Only what the unit tests need (the daemons, tools and integration tests are not run here).
  targets=$(cd build-asan && ctest -N -L unit | sed -n 's/^ *Test *#[0-9]*: *//p')
  # shellcheck disable=SC2086
  cmake --build build-asan -j"$(nproc)" --target $targets
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --output-on-failure -j2 -L unit --timeout 900)
fi
echo "test: all green in $(( $(date +%s) - start )) s"
