#!/usr/bin/env bash
# Checks the sandbox of config/systemd/*.service: `systemd-analyze security --offline=true` rates
# every service at an exposure <= MAX (default 2.0), the hardening the stack promises is there, and
# nothing in it takes away what the daemons need (SCHED_FIFO and mlockall through LimitRTPRIO /
# LimitMEMLOCK, Fast DDS shared memory in /dev/shm, UDP sockets, the shm clean-up after a kill).
# The check proves it can fail: the same unit with its sandbox section removed must score above MAX.
#   unit_security.sh UNITS_DIR [MAX]
# Exit 77 (ctest: skipped) only when systemd-analyze is missing (scripts/packages.txt installs it).
set -euo pipefail
units=$1 max=${2:-2.0}
if ! command -v systemd-analyze >/dev/null; then
  echo "unit_security: SKIPPED: systemd-analyze not found (Debian package systemd, in scripts/packages.txt)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
err() { echo "unit_security: $*"; fail=1; }
exposure() {  # exposure of a unit file, e.g. 1.6
  local out
  out=$(systemd-analyze security --offline=true --no-pager "$1" 2>&1) || true
  sed -n 's/^→ Overall exposure level for .*: \([0-9][0-9.]*\) .*/\1/p' <<<"$out"
}
le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a + 0 <= b + 0) }'; }

fastdds=$(command -v fastdds || true)
n=0
for f in "$units"/*.service; do
  n=$((n + 1))
  s=$(basename "$f")
  e=$(exposure "$f")
  if [ -z "$e" ]; then err "$s: systemd-analyze security printed no exposure"; continue; fi
  le "$e" "$max" || err "$s: exposure $e > $max"

  for want in "ProtectSystem=strict" "ProtectHome=yes" "PrivateTmp=yes" "NoNewPrivileges=yes" \
              "SystemCallFilter=@system-service" "SystemCallArchitectures=native" "ProtectKernelTunables=yes" \
              "ProtectKernelModules=yes" "ProtectKernelLogs=yes" "ProtectControlGroups=yes" "RestrictNamespaces=yes" \
              "LockPersonality=yes" "RestrictSUIDSGID=yes" "LimitMEMLOCK=infinity" "User=threadneedle"; do
    grep -qx "$want" "$f" || err "$s: no line '$want'"
  done
  grep -Eq '^UMask=0?[0-7]?[0-7]7$' "$f" || err "$s: UMask does not keep files from others (UMask=0..7)"
  grep -Eq '^LimitRTPRIO=[1-9][0-9]*$' "$f" || err "$s: LimitRTPRIO is not set"
  # Real time must survive the sandbox.
  grep -Eq '^RestrictRealtime=(yes|true|1|on)' "$f" && err "$s: RestrictRealtime=yes forbids SCHED_FIFO"
  grep -E '^SystemCallFilter=~' "$f" | grep -Eq '@(resources|memlock)' && err "$s: SystemCallFilter denies @resources/@memlock (sched_setscheduler, mlockall)"
  caps=$(sed -n 's/^CapabilityBoundingSet=//p' "$f")
  [ -n "$caps" ] || err "$s: no CapabilityBoundingSet (all capabilities stay in the bounding set)"
  for c in $caps; do
    case $c in CAP_SYS_NICE | CAP_IPC_LOCK) ;; *) err "$s: capability $c in the bounding set (only CAP_SYS_NICE CAP_IPC_LOCK)" ;; esac
  done
  grep -Eq '^AmbientCapabilities=.+' "$f" && err "$s: grants ambient capabilities"
  fam=$(sed -n 's/^RestrictAddressFamilies=//p' "$f")
  for a in AF_UNIX AF_INET AF_INET6 AF_NETLINK; do grep -qw "$a" <<<"$fam" || err "$s: RestrictAddressFamilies lacks $a (DDS / sd_notify)"; done
  grep -Eq '^ReadWritePaths=.*/dev/shm' "$f" || err "$s: /dev/shm (Fast DDS shared memory) is not writable"
  # The shm clean-up after a kill, with the tool's real path on this machine.
  line=$(sed -n 's/^ExecStopPost=-//p' "$f")
  [ "${line% shm clean}" != "$line" ] || err "$s: no 'ExecStopPost=-.../fastdds shm clean'"
  if [ -n "$fastdds" ] && [ -n "$line" ] && [ "${line%% *}" != "$fastdds" ]; then
    err "$s: ExecStopPost runs ${line%% *}, but fastdds is $fastdds here"
  fi
  grep -q '^After=.*network-online.target' "$f" || err "$s: not ordered after network-online.target (DDS over UDP)"
  grep -q '^Wants=.*network-online.target' "$f" || err "$s: does not want network-online.target"

  # The check can fail: without its sandbox the same unit must score above the limit.
  sed '/^# --- sandbox/,/^\[Install\]/{/^\[Install\]/!d}' "$f" > "$tmp/$s"
  e0=$(exposure "$tmp/$s")
  if [ -z "$e0" ] || le "$e0" "$max"; then err "$s without its sandbox scores '$e0', not above $max: the check proves nothing"; fi
  echo "unit_security: $s exposure $e (limit $max; $e0 without its sandbox)"
done
[ "$n" -gt 0 ] || err "no .service in $units"
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "unit_security: $n services at exposure <= $max (each above it without its sandbox)"
