#!/usr/bin/env bash
# The main job on the default world. Today: plan through a generated maze of narrow tilted gaps
# with the MR-search planner (when built) and hand the trajectory from one process to another over
# Fast DDS, printing what arrived and its latency. Later: the four daemons flying in SITL.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
./scripts/setup.sh
bin=build/bin
out=${TN_DEMO_OUT:-/tmp/tn-demo}
mkdir -p "$out"

if "$bin/tn" help | grep -q '^  plan '; then
  echo "demo: generating a 5-wall maze (seed 100) and planning through its gaps"
  "$bin/tn" world maze --seed 100 --walls 5 --out "$out/maze"
  start=$(python3 -c "import yaml;d=yaml.safe_load(open('$out/maze.yaml'));print(','.join(map(str,d['start'])))")
  goal=$(python3 -c "import yaml;d=yaml.safe_load(open('$out/maze.yaml'));print(','.join(map(str,d['goal'])))")
  "$bin/tn" plan --map "$out/maze.pcd" --start "$start" --goal "$goal" --out "$out/maze_traj.json" \
    --plot "$out/maze_traj.png"
  echo "demo: trajectory in $out/maze_traj.json, picture in $out/maze_traj.png"
fi

echo "demo: two processes over Fast DDS: tn dds recv-trajectory <- tn dds send-trajectory"
export TN_DDS_DOMAIN=${TN_DDS_DOMAIN:-42}
"$bin/tn" dds recv-trajectory --count 3 --timeout-s 20 &
recv=$!
sleep 0.5
"$bin/tn" dds send-trajectory --count 3 --interval-ms 200
wait $recv
echo "demo: done"
