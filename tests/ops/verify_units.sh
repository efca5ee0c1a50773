#!/usr/bin/env bash
# Checks config/systemd/: every unit passes `systemd-analyze verify` (no warning either), with
# /opt/threadneedle/{bin,config} substituted by this build's bin/ and the repository's config/ so
# that ExecStart binaries and config files resolve; and the properties the stack relies on are set.
#   verify_units.sh UNITS_DIR BIN_DIR REPO_DIR
set -euo pipefail
units=$1 bin=$(cd "$2" && pwd) repo=$(cd "$3" && pwd)
command -v systemd-analyze >/dev/null || { echo "verify_units: systemd-analyze not found (package systemd)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
err() { echo "verify_units: $*"; fail=1; }

services=(tn-driver tn-mapper tn-planner tn-tracker)
for s in "${services[@]}"; do [ -f "$units/$s.service" ] || err "$units/$s.service is missing"; done
[ -f "$units/tn-stack.target" ] || err "$units/tn-stack.target is missing"

for f in "$units"/*.service "$units"/*.target; do
  sed -e "s|/opt/threadneedle/bin|$bin|g" -e "s|/opt/threadneedle/config|$repo/config|g" \
      -e "s|^WorkingDirectory=/opt/threadneedle$|WorkingDirectory=$repo|" "$f" > "$tmp/$(basename "$f")"
done
if ! out=$(cd "$tmp" && systemd-analyze verify --man=no ./*.service ./*.target 2>&1); then
  err "systemd-analyze verify failed:"; echo "$out"
elif [ -n "$out" ]; then
  err "systemd-analyze verify warned:"; echo "$out"
fi

for s in "${services[@]}"; do
  f="$units/$s.service"
  [ -f "$f" ] || continue
  for want in "Type=notify" "Restart=on-failure" "PartOf=tn-stack.target" "WantedBy=tn-stack.target" \
              "Environment=TN_DDS_PROFILE=" "EnvironmentFile=-/etc/threadneedle/stack.env" "ExecStart=/opt/threadneedle/bin/$s "; do
    grep -q "^$want" "$f" || err "$f: no line starting with '$want'"
  done
  # The domain is one setting for the whole stack (the profile's <domainId>, else 73; stack.env may
  # override it for all units at once): no unit pins its own.
  grep -q '^Environment=.*TN_DDS_DOMAIN' "$f" && err "$f: sets TN_DDS_DOMAIN itself (the domain is the stack's one setting)"
  grep -Eq '^WatchdogSec=[1-9]' "$f" || err "$f: WatchdogSec is not set to a positive time"
  grep -q "$s.service" <(grep '^Wants=' "$units/tn-stack.target") || err "tn-stack.target does not want $s.service"
  # Every config file named on the command line or in Environment= exists in the repository.
  for p in $(grep -oE '/opt/threadneedle/config/[^ ]+' "$f"); do
    [ -e "$repo/config/${p#/opt/threadneedle/config/}" ] || err "$f: $p has no counterpart in $repo/config"
  done
done
for s in tn-planner tn-tracker; do
  f="$units/$s.service"
  [ -f "$f" ] || continue
  grep -Eq '^LimitRTPRIO=[1-9][0-9]*$' "$f" || err "$f: LimitRTPRIO is not set"
  grep -Eq '^LimitMEMLOCK=(infinity|[1-9])' "$f" || err "$f: LimitMEMLOCK is not set"
done
# The RT limit must allow the priority each daemon's config asks for (tracker 80 > driver 70 > planner 60 > mapper 50).
for pair in tn-tracker:80 tn-driver:70 tn-planner:60 tn-mapper:50; do
  s=${pair%%:*} prio=${pair##*:}
  lim=$(sed -n 's/^LimitRTPRIO=//p' "$units/$s.service")
  if [ -n "$lim" ] && [ "$lim" -lt "$prio" ]; then err "$s.service: LimitRTPRIO=$lim is below its priority $prio"; fi
done
if [ "$fail" -ne 0 ]; then exit 1; fi
# The check itself must be able to fail: a unit with a missing binary and a misspelt key is rejected.
mkdir "$tmp/bad"
sed -e "s|^ExecStart=/opt/threadneedle/bin/tn-driver|ExecStart=$bin/tn-no-such-daemon|" -e 's|^Restart=|Restartt=|' \
    "$units/tn-driver.service" > "$tmp/bad/tn-driver.service"
if out=$(cd "$tmp/bad" && systemd-analyze verify --man=no ./tn-driver.service 2>&1) && [ -z "$out" ]; then
  echo "verify_units: systemd-analyze verify accepted a broken unit; the check proves nothing"; exit 1
fi
echo "verify_units: ${#services[@]} services + tn-stack.target verified (and a broken copy rejected)"
