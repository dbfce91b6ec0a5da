#!/usr/bin/env bash
# A launch-free warehouse stack: map_publisher and planner_node together.
#
#   scripts/warehouse_stack.sh [MAP.yaml] [PARAMS.yaml]
#
# MAP.yaml defaults to the bundled Nav2 warehouse map, PARAMS.yaml to
# config/warehouse.yaml. Then, from another terminal:
#   send_goal 12.0 22.0 --start -13.0 -22.0
# or use RViz's "2D Pose Estimate" and "2D Goal Pose".
#
# Stopping: Ctrl-C, SIGINT or SIGTERM to this script stops both nodes (exit 0);
# when one node ends on its own (e.g. a map it cannot load) the other is
# stopped too and the script exits with that node's code. Each node runs in a
# process group of its own and the whole group is signalled: `ros2 run` does
# not pass signals on to the node it starts, so signalling its pid alone is
# not enough. A node still running 10 s after SIGTERM gets SIGKILL.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

map=${1:-}
params=${2:-$AACO_CONFIG_DIR/warehouse.yaml}
if [ ! -f "$params" ]; then
    echo "warehouse_stack.sh: parameter file not found: $params" >&2
    exit 2
fi
if [ -n "$map" ] && [ ! -f "$map" ]; then
    echo "warehouse_stack.sh: map file not found: $map" >&2
    exit 2
fi

# Job control: every background job gets its own process group (pgid = its pid).
set -m
pids=()

stop() {
    trap - INT TERM EXIT
    aaco_stop_groups "${pids[@]}"
    exit "$1"
}
trap 'stop 0' INT TERM
trap 'stop $?' EXIT

echo "starting map_publisher ${map:-(bundled warehouse map)}" >&2
aaco_run map_publisher ${map:+"$map"} &
pids+=($!)
echo "starting planner_node with $params" >&2
aaco_run planner_node --ros-args --params-file "$params" &
pids+=($!)
echo "warehouse_stack.sh: running (process groups ${pids[*]}); Ctrl-C stops both" >&2
# Return as soon as either one ends (or on a signal, whose trap runs stop).
wait -n
code=$?
echo "warehouse_stack.sh: a node ended with code $code; stopping the other" >&2
stop $((code == 0 ? 1 : code))
