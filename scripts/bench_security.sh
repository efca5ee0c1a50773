#!/usr/bin/env bash
# Odometry -> command latency over DDS with and without DDS Security: `tn latency` (this process
# plays tn-driver, a real tn-tracker answers) once with config/dds/threadneedle.xml and once with
# config/dds/threadneedle-secure.xml (credentials from scripts/make_certs.sh in a temporary
# directory), the same number of cycles. Prints both LATENCY lines and a table.
#   scripts/bench_security.sh [--count N] [--bin DIR]     (default 3000 cycles = 30 s each, build/bin)
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
count=3000 bin=$repo/build/bin
while [ $# -gt 0 ]; do
  case "$1" in
    --count) count=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    *) echo "bench_security: unknown option '$1'" >&2; exit 2 ;;
  esac
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$repo/scripts/make_certs.sh" "$tmp/sec" >/dev/null
unset TN_DDS_IDENTITY
declare -A line
for mode in plain secure; do
  profile=$repo/config/dds/threadneedle.xml
  [ "$mode" = secure ] && profile=$repo/config/dds/threadneedle-secure.xml
  line[$mode]=$(TN_DDS_SECURITY_DIR=$tmp/sec "$bin/tn" latency --count "$count" --profile "$profile" | grep '^LATENCY {')
  echo "$mode: ${line[$mode]}"
done
field() { sed -n "s/.*\"$2\": \([0-9.]*\).*/\1/p" <<<"${line[$1]}"; }
echo "| DDS | p50 ms | p90 ms | p99 ms | max ms |"
echo "|---|---|---|---|---|"
for mode in plain secure; do
  echo "| $mode | $(field $mode p50_ms) | $(field $mode p90_ms) | $(field $mode p99_ms) | $(field $mode max_ms) |"
done
