#!/usr/bin/env bash
# Start the aaco_planner node with a parameter file.
#
#   scripts/run_planner.sh [PARAMS.yaml] [extra --ros-args arguments...]
#
# PARAMS.yaml defaults to config/warehouse.yaml. Extra arguments go after the
# params file, e.g.:  scripts/run_planner.sh config/aaco_planner.yaml -p beta:=5.0
# Works in a sourced colcon workspace (ros2 run) and in a virtual environment
# with the package installed (planner_node on PATH). Ctrl-C, SIGINT or SIGTERM
# to this script stop the node (its whole process group: `ros2 run` does not
# pass signals on); the script exits with the node's code, 0 after a signal.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

params=${1:-$AACO_CONFIG_DIR/warehouse.yaml}
[ $# -gt 0 ] && shift
if [ ! -f "$params" ]; then
    echo "run_planner.sh: parameter file not found: $params" >&2
    exit 2
fi
echo "starting planner_node with $params" >&2
set -m  # the node in a process group of its own
aaco_run planner_node --ros-args --params-file "$params" "$@" &
pid=$!
trap 'trap - INT TERM; aaco_stop_groups "$pid"; exit 0' INT TERM
wait "$pid"
