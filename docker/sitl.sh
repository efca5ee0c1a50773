#!/bin/sh
# The runtime image's default command: the installed stack flies a generated maze in SITL
# (`tn fly` starts tn-driver, tn-mapper, tn-planner, tn-tracker from /opt/threadneedle/bin).
#   sitl.sh [WALLS] [SEED]      (defaults 3, 3); output in $TN_OUT (default /tmp/tn), last line FLY {...}
set -eu
walls=${1:-3} seed=${2:-3} out=${TN_OUT:-/tmp/tn}
mkdir -p "$out"
tn world maze --walls "$walls" --seed "$seed" --out "$out/maze" --mission-out "$out/mission.yaml"
exec tn fly --world "$out/maze.stl" --mission "$out/mission.yaml" --out "$out/fly" --timeout-s 120
