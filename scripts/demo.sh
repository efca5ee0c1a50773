#!/usr/bin/env bash
# The main job: the four daemons (tn-driver sim backend, tn-mapper, tn-planner, tn-tracker) fly a
# quadrotor through unseen narrow tilted gaps in SITL, headless, over Fast DDS (`tn fly`).
#
#   scripts/demo.sh                                  default: 3-wall maze, seed $TN_DEMO_SEED (3)
#   scripts/demo.sh --world FILE.stl --mission FILE.yaml [--start x,y,z]
#   options: --seed N, --walls N, --out DIR (default $TN_DEMO_OUT or /tmp/tn-demo), --rate-factor F,
#            --timeout-s S (sim seconds; --timeout: old spelling), --no-setup (skip scripts/setup.sh)
#
# Prints progress and a summary (goal, contacts, gap tracking error, replans, planning times), writes
# OUT/flight.png (top and side view) and ends with one line `RESULT {...}`. Exit 0 when the goal was
# reached with no contact. Ctrl-C stops every daemon (tn fly forwards it; the trap here too).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

world="" mission="" start="" seed=${TN_DEMO_SEED:-3} walls=3 out=${TN_DEMO_OUT:-/tmp/tn-demo}
rate="" timeout=120 setup=1
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --world) world=$2; shift 2 ;;
    --mission) mission=$2; shift 2 ;;
    --start) start=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --walls) walls=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --rate-factor) rate=$2; shift 2 ;;
    --timeout-s|--timeout) timeout=$2; shift 2 ;;
    --no-setup) setup=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "demo: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ -n "$world" ] && [ -z "$mission" ]; then echo "demo: --world needs --mission FILE.yaml" >&2; exit 2; fi
if [ -z "$world" ] && [ -n "$mission" ]; then echo "demo: --mission needs --world FILE.stl" >&2; exit 2; fi
for f in "$world" "$mission"; do
  if [ -n "$f" ] && [ ! -f "$f" ]; then echo "demo: '$f' does not exist" >&2; exit 2; fi
done

[ "$setup" = 1 ] && ./scripts/setup.sh
bin=${TN_BIN_DIR:-$repo/build/bin}   # TN_BIN_DIR: binaries of another build (with --no-setup)
mkdir -p "$out"

fly_pid=""
cleanup() {
  if [ -n "$fly_pid" ] && kill -0 "$fly_pid" 2>/dev/null; then
    kill -TERM "$fly_pid" 2>/dev/null || true
    wait "$fly_pid" 2>/dev/null || true
  fi
}
trap cleanup EXIT
trap 'cleanup; exit 130' INT TERM

obstacles=""
if [ -z "$world" ]; then
  echo "demo: generating a $walls-wall maze with narrow tilted gaps (seed $seed)"
  # The mission: the maze's goal (the planner sees only the mission, never the world file).
  mission=$out/mission.yaml
  "$bin/tn" world maze --walls "$walls" --seed "$seed" --out "$out/maze" --mission-out "$mission"
  world=$out/maze.stl
  obstacles=$out/maze.pcd
else
  # The simulator needs the mesh; for the picture a PCD next to it, else the mesh itself is sampled.
  pcd=${world%.*}.pcd
  if [ -f "$pcd" ]; then obstacles=$pcd; else obstacles=$world; fi
fi

args=(--world "$world" --mission "$mission" --out "$out/fly" --timeout-s "$timeout")
[ -n "$start" ] && args+=(--start "$start")
[ -n "$rate" ] && args+=(--rate-factor "$rate")
echo "demo: flying: tn fly ${args[*]}"
set +e
"$bin/tn" fly "${args[@]}" --bin "$bin" >"$out/fly.txt" 2>&1 &
fly_pid=$!
tail -n +1 -f "$out/fly.txt" --pid "$fly_pid" &   # progress; ends with tn fly
tail_pid=$!
wait "$fly_pid"
wait "$tail_pid" 2>/dev/null
set -e
fly_pid=""
line=$(grep '^FLY {' "$out/fly.txt" | tail -1 || true)
if [ -z "$line" ]; then echo "demo: tn fly printed no summary (see $out/fly/*.log)" >&2; exit 1; fi
json=${line#FLY }

/usr/bin/python3 scripts/plot_flight.py "$out/fly" "$obstacles" "$out/flight.png" \
  --title "threadneedle SITL: $(basename "$world")" || echo "demo: the plot failed (flight data in $out/fly)"

result=$(/usr/bin/python3 - "$json" <<'EOF'
import json, sys
d = json.loads(sys.argv[1])
keys = ["reached", "contacts", "gap_rms_error_m", "replans", "replan_median_ms", "flight_time_s"]
print(json.dumps({k: d.get(k) for k in keys}))
r = d.get("replan_rate_hz")
print(f"demo: replanning rate {r} plans/s of flight, {d.get('plan_failures')} failed attempts; "
      f"stage medians [ms] {d.get('stage_median_ms')}", file=sys.stderr)
EOF
)
echo "demo: flight data in $out/fly, picture in $out/flight.png"
echo "RESULT $result"
case "$result" in *'"reached": true, "contacts": 0,'*) exit 0 ;; *) exit 1 ;; esac
