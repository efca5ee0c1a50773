#!/usr/bin/env bash
# The four daemons load no PCL, VTK or Boost shared library (PCD reading lives in tn::mapio, which
# only the `tn` tool links): `ldd` of each daemon must list none of them. The check can fail: `tn`
# itself must list libpcl_io (else the pattern, or ldd, proves nothing).
#   daemon_libs.sh BIN_DIR
set -euo pipefail
bin=$1
command -v ldd >/dev/null || { echo "daemon_libs: ldd not found (package libc-bin)"; exit 1; }
pattern='lib(pcl|vtk|boost)[^ ]*\.so'
fail=0
for d in tn-driver tn-mapper tn-planner tn-tracker; do
  [ -x "$bin/$d" ] || { echo "daemon_libs: $bin/$d missing"; fail=1; continue; }
  libs=$(ldd "$bin/$d")
  if grep -q 'not found' <<<"$libs"; then echo "daemon_libs: $d: unresolved libraries:"; grep 'not found' <<<"$libs"; fail=1; fi
  bad=$(grep -Eo "$pattern" <<<"$libs" | sort -u || true)
  if [ -n "$bad" ]; then
    echo "daemon_libs: $d links $(wc -l <<<"$bad") PCL/VTK/Boost libraries: $(tr '\n' ' ' <<<"$bad")"
    fail=1
  else
    echo "daemon_libs: $d: $(wc -l <<<"$libs") ldd lines, no PCL/VTK/Boost"
  fi
done
# (ldd's output in a variable: `ldd | grep -q` under pipefail fails when grep exits first and ldd
# gets SIGPIPE, which made the control fail at random.)
tn_libs=$(ldd "$bin/tn")
tn_pcl=$(grep -Ec "$pattern" <<<"$tn_libs" || true)
if ! grep -q 'libpcl_io' <<<"$tn_libs"; then
  echo "daemon_libs: tn does not list libpcl_io either: the check cannot tell"; fail=1
else
  echo "daemon_libs: control: tn lists $tn_pcl PCL/VTK/Boost libraries"
fi
exit $fail
