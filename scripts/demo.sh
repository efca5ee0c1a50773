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
  echo "demo: generating a maze wall with a narrow tilted gap (seed 7) and planning through it"
  "$bin/tn" world maze --seed 7 --walls 1 --out "$out/maze"
  read -r start goal < <(/usr/bin/python3 -c "import yaml;d=yaml.safe_load(open('$out/maze.yaml'));print(','.join(map(str,d['start'])), ','.join(map(str,d['goal'])))")
  if "$bin/tn" plan --map "$out/maze.pcd" --start "$start" --goal "$goal" --out "$out/maze_traj.json" \
      --plot "$out/maze_traj.png"; then
    echo "demo: verified trajectory in $out/maze_traj.json, picture in $out/maze_traj.png"
  else
    echo "demo: planning did not succeed on this world (see the reason above and $out/maze_traj.png if written)"
  fi
fi

echo "demo: two processes over Fast DDS: tn dds recv-trajectory <- tn dds send-trajectory"
export TN_DDS_DOMAIN=${TN_DDS_DOMAIN:-42}
"$bin/tn" dds recv-trajectory --count 3 --timeout-s 20 &
recv=$!
sleep 0.5
"$bin/tn" dds send-trajectory --count 3 --interval-ms 200
wait $recv
echo "demo: done"
