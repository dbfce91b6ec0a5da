#!/usr/bin/env bash
# A launch-free warehouse stack: map_publisher and planner_node together.
#
#   scripts/warehouse_stack.sh [MAP.yaml] [PARAMS.yaml]
#
# MAP.yaml defaults to the bundled Nav2 warehouse map, PARAMS.yaml to
# config/warehouse.yaml. Then, from another terminal:
#   send_goal 12.0 22.0 --start -13.0 -22.0
# or use RViz's "2D Pose Estimate" and "2D Goal Pose". Ctrl-C stops both.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

map=${1:-}
params=${2:-$AACO_CONFIG_DIR/warehouse.yaml}
if [ ! -f "$params" ]; then
    echo "warehouse_stack.sh: parameter file not found: $params" >&2
    exit 2
fi

pids=()
stop() {
    trap - INT TERM EXIT
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
}
trap stop INT TERM EXIT

echo "starting map_publisher ${map:-(bundled warehouse map)}" >&2
aaco_run map_publisher ${map:+"$map"} &
pids+=($!)
echo "starting planner_node with $params" >&2
aaco_run planner_node --ros-args --params-file "$params" &
pids+=($!)
# Return as soon as either one ends (or on Ctrl-C); stop() ends the other.
wait -n
