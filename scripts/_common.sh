# Shared helpers for the scripts in this folder (sourced, not run).
# Finds the package's config folder and runs a console script of aaco_planner
# the way the environment allows: `ros2 run` in a sourced colcon workspace,
# else the console script on PATH (a virtual environment with the package
# installed), else the checkout's .venv (made by `make demo`), else
# `python3 -m` from a source checkout.

AACO_SCRIPT_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# Source checkout: scripts/ next to config/; colcon install: share/aaco_planner/{scripts,config}.
AACO_CONFIG_DIR=$(cd "$AACO_SCRIPT_DIR/../config" 2>/dev/null && pwd || true)

aaco_run() {
    local name=$1
    shift
    local module
    case $name in
        planner_node) module=aaco_planner.ros.planner_node ;;
        map_publisher) module=aaco_planner.ros.map_publisher ;;
        send_goal) module=aaco_planner.ros.send_goal ;;
        *) echo "aaco_run: unknown program $name" >&2; return 2 ;;
    esac
    if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix aaco_planner >/dev/null 2>&1; then
        exec ros2 run aaco_planner "$name" "$@"
    elif command -v "$name" >/dev/null 2>&1; then
        exec "$name" "$@"
    elif [ -x "$AACO_SCRIPT_DIR/../.venv/bin/$name" ]; then
        # the virtual environment that `make demo` / `make test` create
        exec "$AACO_SCRIPT_DIR/../.venv/bin/$name" "$@"
    else
        PYTHONPATH="$AACO_SCRIPT_DIR/..${PYTHONPATH:+:$PYTHONPATH}" exec "${PYTHON:-python3}" -m "$module" "$@"
    fi
}

# Stop background jobs started under `set -m` (each is a process group, pgid =
# its pid): SIGTERM to every whole group, since `ros2 run` does not pass signals
# on to the node it starts; SIGKILL to a group still alive after 10 s.
aaco_stop_groups() {
    local pid
    for pid in "$@"; do kill -TERM -- "-$pid" 2>/dev/null || true; done
    local deadline=$((SECONDS + 10))
    for pid in "$@"; do
        while kill -0 -- "-$pid" 2>/dev/null && [ "$SECONDS" -lt "$deadline" ]; do
            sleep 0.1
        done
        if kill -0 -- "-$pid" 2>/dev/null; then
            echo "$(basename "$0"): process group $pid ignored SIGTERM; killing it" >&2
            kill -KILL -- "-$pid" 2>/dev/null || true
        fi
    done
    wait 2>/dev/null
}
