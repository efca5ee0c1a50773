#!/usr/bin/env bash
# The daemons' log lines carry syslog priorities for journald exactly when $JOURNAL_STREAM names
# their stderr (as systemd sets it): a real tn-mapper, its stderr a file whose "<dev>:<ino>" is put in
# $JOURNAL_STREAM the way systemd does, must start its lines with "<6>" (info) and its fatal
# one-line error with "<3>"; with $JOURNAL_STREAM unset or naming another file, no prefix.
#   journal_priority.sh BIN_DIR REPO_DIR
set -euo pipefail
bin=$1 repo=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
err() { echo "journal_priority: $*"; fail=1; }

# 1. Bad input: one line at priority 3 (err), naming the file.
: >"$tmp/bad.log"
set +e
JOURNAL_STREAM=$(stat -c '%d:%i' "$tmp/bad.log") "$bin/tn-mapper" --config "$tmp/nope.yaml" 2>>"$tmp/bad.log"
rc=$?
set -e
[ "$rc" -eq 2 ] || err "tn-mapper --config nope.yaml exited $rc, not 2"
first=$(head -n1 "$tmp/bad.log")
case $first in "<3>tn-mapper: "*nope.yaml*) ;; *) err "bad-input line is not '<3>tn-mapper: ...nope.yaml...': '$first'" ;; esac
# Same without the journal: the plain line.
"$bin/tn-mapper" --config "$tmp/nope.yaml" 2>"$tmp/plain.log" || true
case $(head -n1 "$tmp/plain.log") in "tn-mapper: "*) ;; *) err "without JOURNAL_STREAM: '$(head -n1 "$tmp/plain.log")'" ;; esac

# 2. A running daemon's info lines at priority 6.
run_mapper() {  # $1 log file, $2 JOURNAL_STREAM value ("" unset)
  (
    cd "$repo"
    export TN_DDS_PROFILE=$repo/config/dds/threadneedle-shm.xml TN_DDS_DOMAIN=$((100 + $$ % 100))
    if [ -n "$2" ]; then export JOURNAL_STREAM=$2; else unset JOURNAL_STREAM; fi
    exec "$bin/tn-mapper" --config "$repo/config/mapper.yaml"
  ) 2>>"$1" &
  local pid=$!
  sleep 1.5
  kill -TERM "$pid" 2>/dev/null || true
  wait "$pid" || true
}
: >"$tmp/run.log"
run_mapper "$tmp/run.log" "$(stat -c '%d:%i' "$tmp/run.log")"
grep -q '^<6>\[tn-mapper\] I ' "$tmp/run.log" || { err "no '<6>[tn-mapper] I' line:"; cat "$tmp/run.log"; }
grep -q '^\[tn-mapper\]' "$tmp/run.log" && err "a tn-mapper line without its priority: $(grep -m1 '^\[tn-mapper\]' "$tmp/run.log")"
# JOURNAL_STREAM inherited but naming another file (stderr redirected): plain lines.
: >"$tmp/other.log"
run_mapper "$tmp/other.log" "$(stat -c '%d:%i' "$tmp/bad.log")"
grep -q '^\[tn-mapper\] I ' "$tmp/other.log" || { err "stderr not the journal stream, yet no plain line:"; cat "$tmp/other.log"; }
grep -q '^<[0-7]>' "$tmp/other.log" && err "priority prefix although stderr is not the journal stream"
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "journal_priority: <3> on the fatal line, <6> on info lines under JOURNAL_STREAM; plain otherwise"
