"""
``make demo``: plan across Nav2's warehouse map with the real ROS 2 nodes.

What it does, saying so as it goes:

1. starts ``map_publisher`` with the bundled Nav2 warehouse map and
   ``planner_node`` with ``config/warehouse.yaml`` as subprocesses, on a
   ROS_DOMAIN_ID of its own (locked like the tests' domains, see
   :mod:`aaco_planner.ros.domains`, so a test run never shares it) with
   discovery limited to this machine;
2. waits for the planner's ``inflated_map`` (the map arrived and was inflated);
3. calls ``make_plan`` from one corner of the warehouse to the other;
4. prints status, length, planning time, iterations and dead ants (from the
   planner's ``/diagnostics``) and writes ``demo_output/warehouse_plan.png``;
5. stops both nodes with SIGINT and reports their exit codes.

Run it with ``python -m aaco_planner.demo`` (``make demo`` does).  The exit
code is 0 when a path was found and both nodes exited cleanly.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path as FilePath
import signal
import subprocess
import sys
import time

__all__ = ['main', 'DEMO_START_XY_M', 'DEMO_GOAL_XY_M']

#: Start and goal [m] on the warehouse map: the lower-left and the upper-right
#: aisle, free after a 0.3 m inflation (checked before planning).
DEMO_START_XY_M = (-13.0, -22.0)
DEMO_GOAL_XY_M = (12.0, 22.0)
_ROBOT_RADIUS_M = 0.3
_SEED = 1


def _say(text: str) -> None:
    print(f'[demo] {text}', flush=True)


def _params_file() -> FilePath:
    """Return config/warehouse.yaml from the source tree or the installed share folder."""
    here = FilePath(__file__).resolve().parent
    candidates = [here.parent / 'config' / 'warehouse.yaml',
                  FilePath(sys.prefix) / 'share' / 'aaco_planner' / 'config' / 'warehouse.yaml']
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(FilePath(get_package_share_directory('aaco_planner'))
                          / 'config' / 'warehouse.yaml')
    except Exception:  # noqa: B902 - ament_index is optional here
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError('config/warehouse.yaml not found in ' +
                            ', '.join(str(c) for c in candidates))


def _pick_domain() -> int | None:
    """Return a ROS_DOMAIN_ID locked for this process (tests take theirs the same way)."""
    from aaco_planner.ros.domains import lock_domain_id
    return lock_domain_id()


def _stop(name: str, process: subprocess.Popen) -> int:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            _say(f'{name} did not stop within 10 s after SIGINT; killing it')
            process.kill()
            process.wait()
    return process.returncode


def _draw(png: FilePath, original, inflated, path_xy, start_xy, goal_xy, title: str) -> bool:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import ListedColormap
        from matplotlib.figure import Figure
    except ImportError:
        _say('matplotlib is not installed: no PNG (pip install matplotlib)')
        return False
    import numpy as np

    image = np.zeros(original.shape, dtype=np.uint8)       # 0 free
    image[inflated.blocked] = 1                             # 1 inflation
    image[original.blocked] = 2                             # 2 obstacle
    extent = (original.origin_x_m, original.origin_x_m + original.width * original.resolution_m,
              original.origin_y_m, original.origin_y_m + original.height * original.resolution_m)
    figure = Figure(figsize=(6.0, 9.0), dpi=120)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot(1, 1, 1)
    axes.imshow(image, origin='lower', extent=extent, interpolation='nearest',
                cmap=ListedColormap(['white', '#bbbbbb', 'black']), vmin=0, vmax=2)
    if len(path_xy):
        axes.plot(path_xy[:, 0], path_xy[:, 1], '-', color='tab:blue', linewidth=2.0,
                  label='nav_msgs/Path from make_plan')
    axes.plot(*start_xy, 'o', color='tab:green', markersize=9, label='start')
    axes.plot(*goal_xy, '*', color='tab:red', markersize=14, label='goal')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')
    axes.set_title(title, fontsize=9)
    axes.legend(loc='lower right', fontsize=8)
    figure.tight_layout()
    figure.savefig(str(png))
    return True


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return 0 on success."""
    parser = argparse.ArgumentParser(prog='python -m aaco_planner.demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--output', default='demo_output', help='folder for the PNG and logs')
    parser.add_argument('--timeout', type=float, default=45.0,
                        help='seconds to wait for each step (default 45)')
    options = parser.parse_args(argv)
    started = time.monotonic()

    domain_id = _pick_domain()
    if domain_id is None:
        _say('no free ROS_DOMAIN_ID: every one is locked by a test run or another demo')
        return 1
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    output = FilePath(options.output)
    output.mkdir(parents=True, exist_ok=True)

    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import bundled_map_path
    from aaco_planner.mapfiles import load_map_server_yaml

    map_yaml = bundled_map_path('warehouse')
    params = _params_file()
    _say(f'map: {map_yaml} (Nav2 warehouse map, Apache-2.0)')
    loaded = load_map_server_yaml(map_yaml)
    original = loaded.to_grid()
    _say(f'  {original.width} x {original.height} cells at {original.resolution_m} m/cell '
         f'= {original.width * original.resolution_m:.1f} x '
         f'{original.height * original.resolution_m:.1f} m')
    local_inflated = inflate(original, _ROBOT_RADIUS_M)
    for name, xy in (('start', DEMO_START_XY_M), ('goal', DEMO_GOAL_XY_M)):
        cell = local_inflated.world_to_cell(*xy)
        if not local_inflated.is_free(*cell):
            _say(f'{name} {xy} is not free after {_ROBOT_RADIUS_M} m inflation; '
                 'the bundled map changed?')
            return 1
    _say(f'start ({DEMO_START_XY_M[0]}, {DEMO_START_XY_M[1]}) m, goal ({DEMO_GOAL_XY_M[0]}, '
         f'{DEMO_GOAL_XY_M[1]}) m: both free after {_ROBOT_RADIUS_M} m inflation')
    _say(f'ROS_DOMAIN_ID={domain_id} (locked for this run), discovery limited to this machine')

    env = dict(os.environ)
    package_root = str(FilePath(__file__).resolve().parent.parent)
    env['PYTHONPATH'] = package_root + (os.pathsep + env['PYTHONPATH']
                                        if env.get('PYTHONPATH') else '')
    # A node that crashes (e.g. SIGSEGV on shutdown) then leaves its threads' stacks in its log.
    env['PYTHONFAULTHANDLER'] = '1'
    logs = {name: open(output / f'{name}.log', 'w') for name in ('map_publisher',
                                                                 'planner_node')}
    processes: dict[str, subprocess.Popen] = {}
    success = False
    try:
        _say(f'starting map_publisher (log: {output / "map_publisher.log"})')
        processes['map_publisher'] = subprocess.Popen(
            [sys.executable, '-m', 'aaco_planner.ros.map_publisher', str(map_yaml)],
            env=env, stdout=logs['map_publisher'], stderr=subprocess.STDOUT)
        _say(f'starting planner_node with {params} (log: {output / "planner_node.log"})')
        processes['planner_node'] = subprocess.Popen(
            [sys.executable, '-m', 'aaco_planner.ros.planner_node', '--ros-args',
             '--params-file', str(params), '-p', f'robot_radius:={_ROBOT_RADIUS_M}',
             '-p', f'seed:={_SEED}'],
            env=env, stdout=logs['planner_node'], stderr=subprocess.STDOUT)
        success = _run_client(options, output, original, processes)
    finally:
        _say('stopping the nodes with SIGINT')
        codes = {name: _stop(name, process) for name, process in processes.items()}
        for log in logs.values():
            log.close()
        for name, code in codes.items():
            _say(f'  {name} exited with code {code}')
    clean = all(code == 0 for code in codes.values())
    verdict = 'success' if success and clean else f'FAILED (see the logs in {output})'
    _say(f'done in {time.monotonic() - started:.1f} s: {verdict}')
    if not (success and clean):
        for name in processes:
            text = (output / f'{name}.log').read_text(errors='replace').strip()
            if text:
                _say(f'last lines of {name}.log:')
                print('\n'.join(text.splitlines()[-10:]), flush=True)
    return 0 if success and clean else 1


def _run_client(options, output: FilePath, original, processes) -> bool:
    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import OccupancyGrid
    from nav_msgs.srv import GetPlan
    from rclpy.qos import DurabilityPolicy
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from aaco_planner.ros.conversions import grid_from_occupancy_grid
    from aaco_planner.ros.conversions import quaternion_from_yaw
    from aaco_planner.ros.conversions import waypoints_of_path

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('aaco_demo')
    try:
        inflated_msgs: list = []
        diagnostics: list = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(OccupancyGrid, 'inflated_map', inflated_msgs.append, latched)
        node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
        client = node.create_client(GetPlan, 'make_plan')

        def spin_until(predicate, timeout_s: float) -> bool:
            deadline = time.monotonic() + timeout_s
            while not predicate():
                if time.monotonic() > deadline:
                    return False
                for name, process in processes.items():
                    if process.poll() is not None:
                        _say(f'{name} ended early with code {process.returncode}')
                        return False
                rclpy.spin_once(node, timeout_sec=0.1)
            return True

        _say('waiting for the planner to receive the map and publish inflated_map ...')
        t0 = time.monotonic()
        if not spin_until(lambda: bool(inflated_msgs) and client.service_is_ready(),
                          options.timeout):
            _say('the planner did not publish inflated_map / make_plan in time')
            return False
        inflated = grid_from_occupancy_grid(inflated_msgs[-1])
        _say(f'  inflated map received after {time.monotonic() - t0:.1f} s: '
             f'{100.0 * inflated.blocked.mean():.1f} % of the cells are blocked for a '
             f'{_ROBOT_RADIUS_M} m robot')

        request = GetPlan.Request()
        for pose, xy in ((request.start, DEMO_START_XY_M), (request.goal, DEMO_GOAL_XY_M)):
            pose.header.frame_id = 'map'
            pose.pose.position.x, pose.pose.position.y = xy
            pose.pose.orientation = quaternion_from_yaw(0.0)
        _say('calling make_plan across the warehouse ...')
        t0 = time.monotonic()
        future = client.call_async(request)
        if not spin_until(future.done, options.timeout):
            _say('no answer from make_plan in time')
            return False
        elapsed = time.monotonic() - t0
        path = future.result().plan
        spin_until(lambda: bool(diagnostics), 2.0)
        values = {}
        for array in diagnostics:
            for status in array.status:
                if status.name == 'aaco_planner: plan':
                    values = {kv.key: kv.value for kv in status.values}
        xy = waypoints_of_path(path)
        length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
        straight = float(np.hypot(DEMO_GOAL_XY_M[0] - DEMO_START_XY_M[0],
                                  DEMO_GOAL_XY_M[1] - DEMO_START_XY_M[1]))
        _say(f'  answer after {elapsed:.2f} s')
        _say(f'  status:        {values.get("status", "?")} ({values.get("reason", "")})')
        _say(f'  poses:         {len(path.poses)} (frame {path.header.frame_id!r})')
        _say(f'  length:        {length:.2f} m (straight line {straight:.2f} m)')
        if 'planning_time_s' in values:
            _say(f'  planning time: {float(values["planning_time_s"]):.3f} s')
        _say(f'  iterations:    best path found at iteration {values.get("iterations", "?")} '
             f'of {values.get("iterations_run", "?")} run '
             f'({values.get("source", "?")} path returned; '
             f'{values.get("dead_ants", "?")} dead ants)')
        if not path.poses:
            return False
        png = output / 'warehouse_plan.png'
        title = (f'aaco_planner on the Nav2 warehouse map: {length:.1f} m, '
                 f'{values.get("status", "?")}')
        if _draw(png, original, inflated, xy, DEMO_START_XY_M, DEMO_GOAL_XY_M, title):
            _say(f'wrote {png}')
        return True
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
