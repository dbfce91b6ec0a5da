"""
Helpers of the reliability tests: the planner node in a subprocess and a test-side ROS client.

Every node runs on its own ``ROS_DOMAIN_ID`` with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so test runs on one machine do
not see each other.  :class:`PlannerProcess` starts the installed
``planner_node`` (or ``python -m aaco_planner.ros.planner_node`` when the
console script is missing) with its log in a file; :class:`RosSide` is the
test process's own rclpy context in the same domain, spun by a background
thread, with a transient-local map publisher, a ``make_plan`` client and
subscriptions to ``inflated_map``, ``/diagnostics`` and ``/rosout``.
"""

from __future__ import annotations

import array
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np

# One domain lock for the tests and the demo (the other test modules import it from here).
from aaco_planner.ros.domains import fresh_domain_id
from aaco_planner.ros.domains import release_domain_id

try:  # the reliability tests skip cleanly when rclpy is missing
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid
    from nav_msgs.srv import GetPlan
    from rcl_interfaces.msg import Log
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy
    from rclpy.qos import HistoryPolicy
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy
    HAVE_RCLPY = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_RCLPY = False

REPO = Path(__file__).resolve().parents[1]
DIAGNOSTIC_NAME = 'aaco_planner: plan'


def ros_env(domain_id: int) -> dict[str, str]:
    """Return the environment of a node subprocess in ``domain_id``."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env['PYTHONPATH'] = os.pathsep.join([str(REPO), env.get('PYTHONPATH', '')]).rstrip(
        os.pathsep)
    return env


def planner_command() -> list[str]:
    """Return the command that starts the planner node."""
    script = Path(sys.executable).parent / 'planner_node'
    if script.exists():
        return [str(script)]
    found = shutil.which('planner_node')
    if found:
        return [found]
    return [sys.executable, '-m', 'aaco_planner.ros.planner_node']


def ros_args(parameters: dict | None) -> list[str]:
    """Return ``--ros-args -p name:=value ...`` for ``parameters``."""
    if not parameters:
        return []
    args = ['--ros-args']
    for name, value in parameters.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(value)
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


def vm_kib(pid: int, field: str = 'VmRSS') -> int:
    """Return a ``/proc/<pid>/status`` memory field [KiB]."""
    with open(f'/proc/{pid}/status', encoding='ascii') as handle:
        for line in handle:
            if line.startswith(field + ':'):
                return int(line.split()[1])
    raise KeyError(field)


class PlannerProcess:
    """The planner node in a subprocess, its stdout and stderr in one log file."""

    def __init__(self, log_path: Path, domain_id: int, parameters: dict | None = None,
                 extra_args: list[str] | None = None) -> None:
        self.log_path = Path(log_path)
        self.domain_id = domain_id
        self.command = planner_command() + ros_args(parameters) + list(extra_args or [])
        self._log = open(self.log_path, 'ab')
        self.proc = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=ros_env(domain_id), start_new_session=True)

    @property
    def pid(self) -> int:
        """Return the node's process id."""
        return self.proc.pid

    def log(self) -> str:
        """Return the node's output so far."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(encoding='utf-8', errors='replace')

    def wait_for_log(self, text: str, timeout_s: float, after: int = 0) -> bool:
        """Wait until ``text`` appears in the log after character ``after``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.log()[after:]:
                return True
            if self.proc.poll() is not None:
                return text in self.log()[after:]
            time.sleep(0.05)
        return False

    def wait_ready(self, timeout_s: float = 20.0) -> None:
        """Wait for the node's "ready" line; raise with the log if it does not come."""
        if not self.wait_for_log('aaco_planner ready', timeout_s):
            raise RuntimeError(f'planner did not start (exit {self.proc.poll()}):\n{self.log()}')

    def alive(self) -> bool:
        """Tell whether the process still runs."""
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 15.0) -> int | None:
        """Send ``sig`` and wait; kill after ``timeout_s``; return the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self._log.close()
        return self.proc.returncode


def transient_local_qos() -> QoSProfile:
    """Return map_server's QoS: reliable, transient local, depth 1."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def occupancy_msg(values, resolution_m: float = 0.1, origin_xy=(0.0, 0.0),
                  frame_id: str = 'map', *, width: int | None = None,
                  height: int | None = None, quaternion=(0.0, 0.0, 0.0, 1.0),
                  data=None) -> OccupancyGrid:
    """
    Return an ``OccupancyGrid`` from a (rows = y, cols = x) int array.

    ``width``/``height``/``data`` override what ``values`` gives, to build
    malformed maps.
    """
    values = np.asarray(values, dtype=np.int8)
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    msg.info.resolution = float(resolution_m)
    msg.info.height = int(values.shape[0] if height is None else height)
    msg.info.width = int(values.shape[1] if width is None else width)
    msg.info.origin.position.x = float(origin_xy[0])
    msg.info.origin.position.y = float(origin_xy[1])
    q = msg.info.origin.orientation
    q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
    if data is None:
        data = np.ascontiguousarray(values, dtype=np.int8).tobytes()
    msg.data = array.array('b', bytes(data))
    return msg


def pose(x: float, y: float, frame_id: str = 'map', yaw: float = 0.0,
         quaternion=None) -> PoseStamped:
    """Return a PoseStamped at ``(x, y)``."""
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    q = msg.pose.orientation
    if quaternion is None:
        quaternion = (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))
    q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
    return msg


def blocked_of(msg: OccupancyGrid) -> np.ndarray:
    """Return an ``OccupancyGrid``'s ``(height, width)`` blocked mask (value >= 50)."""
    data = np.frombuffer(msg.data, dtype=np.int8) if isinstance(msg.data, array.array) \
        else np.asarray(msg.data, dtype=np.int8)
    return data.reshape(msg.info.height, msg.info.width) >= 50


def path_xy(path) -> np.ndarray:
    """Return a Path's ``(N, 2)`` pose positions."""
    return np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses],
                    dtype=np.float64).reshape(-1, 2)


#: Tolerance [cells] of the path check: OccupancyGrid's resolution is a float32.
_TOL = 1e-4


def path_is_clear_on(path, inflated: OccupancyGrid) -> bool:
    """
    Tell whether ``path`` is clear on the inflated grid message, exactly.

    Every segment between consecutive poses, with its real (off-centre)
    endpoints, must touch no blocked cell (the exact float-endpoint traversal
    of :func:`aaco_planner.core.endpoints.polyline_is_free`).
    """
    from aaco_planner.core.endpoints import polyline_is_free
    from aaco_planner.ros.conversions import grid_from_occupancy_grid

    xy = path_xy(path)
    if len(xy) == 0:
        return False
    return polyline_is_free(grid_from_occupancy_grid(inflated), xy)


class RosSide:
    """The test process's ROS side in one domain: publisher, client, recorders."""

    def __init__(self, domain_id: int, name: str = 'reliability_test') -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.lock = threading.Lock()
        self.inflated: list[OccupancyGrid] = []
        self.diagnostics: list[dict[str, str]] = []
        self.rosout: list[str] = []
        self.map_pub = self.node.create_publisher(OccupancyGrid, 'map', transient_local_qos())
        self.node.create_subscription(OccupancyGrid, 'inflated_map', self._on_inflated,
                                      transient_local_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)
        self.node.create_subscription(
            Log, '/rosout', self._on_rosout,
            QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.client = self.node.create_client(GetPlan, 'make_plan')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: B902 - shutdown races end the spin thread
            pass

    def _on_inflated(self, msg: OccupancyGrid) -> None:
        with self.lock:
            self.inflated.append(msg)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == DIAGNOSTIC_NAME:
                values = {kv.key: kv.value for kv in status.values}
                values['_level'] = int.from_bytes(status.level, 'little') \
                    if isinstance(status.level, bytes) else int(status.level)
                values['_message'] = status.message
                with self.lock:
                    self.diagnostics.append(values)

    def _on_rosout(self, msg: Log) -> None:
        if msg.name.endswith('aaco_planner'):
            with self.lock:
                self.rosout.append(msg.msg)

    def count(self, what: str) -> int:
        """Return how many messages of ``inflated``/``diagnostics``/``rosout`` arrived."""
        with self.lock:
            return len(getattr(self, what))

    def wait_until(self, predicate, timeout_s: float, step_s: float = 0.02) -> bool:
        """Poll ``predicate`` until it is true or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(step_s)
        return bool(predicate())

    def publish_map(self, msg: OccupancyGrid) -> None:
        """Publish ``msg`` on ``map`` (stamped now)."""
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.map_pub.publish(msg)

    def publish_and_wait_inflated(self, msg: OccupancyGrid, timeout_s: float = 15.0):
        """Publish a valid map and return the ``inflated_map`` that answers it."""
        before = self.count('inflated')
        self.publish_map(msg)
        if not self.wait_until(lambda: self.count('inflated') > before, timeout_s):
            raise AssertionError('no inflated_map after publishing a valid map')
        with self.lock:
            return self.inflated[-1]

    def wait_for_service(self, timeout_s: float = 20.0) -> bool:
        """Wait for ``make_plan`` to appear."""
        return self.client.wait_for_service(timeout_sec=timeout_s)

    def make_plan_async(self, start: PoseStamped, goal: PoseStamped, tolerance: float = 0.0,
                        client=None):
        """Send a ``make_plan`` request; return its future."""
        request = GetPlan.Request(start=start, goal=goal, tolerance=float(tolerance))
        return (client or self.client).call_async(request)

    def wait_future(self, future, timeout_s: float, client=None):
        """Wait for ``future``; on timeout forget the request and raise TimeoutError."""
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        if not future.done():
            (client or self.client).remove_pending_request(future)
            raise TimeoutError(f'make_plan did not answer within {timeout_s} s')
        return future.result()

    def make_plan(self, start: PoseStamped, goal: PoseStamped, tolerance: float = 0.0,
                  timeout_s: float = 30.0):
        """
        Call ``make_plan``; return ``(path, diagnostics)``.

        ``diagnostics`` is the ``/diagnostics`` entry that the plan produced
        (the node publishes it before it answers), or None if none came
        within two seconds after the answer.  Meant for one caller at a time.
        """
        before = self.count('diagnostics')
        future = self.make_plan_async(start, goal, tolerance)
        path = self.wait_future(future, timeout_s).plan
        self.wait_until(lambda: self.count('diagnostics') > before, 2.0)
        with self.lock:
            diag = self.diagnostics[-1] if len(self.diagnostics) > before else None
        return path, diag

    def close(self) -> None:
        """Shut the context down and join the spin thread."""
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=3.0)
        for step in (self.executor.shutdown, self.node.destroy_node):
            try:
                step()
            except Exception:  # noqa: B902 - already shut down
                pass


class Session:
    """A planner node in a subprocess plus a :class:`RosSide` in its domain."""

    def __init__(self, log_path: Path, parameters: dict | None = None,
                 extra_args: list[str] | None = None) -> None:
        self.domain_id = fresh_domain_id(lease=True)
        self.node = PlannerProcess(log_path, self.domain_id, parameters, extra_args)
        self.ros = RosSide(self.domain_id)
        try:
            self.node.wait_ready()
            if not self.ros.wait_for_service(20.0):
                raise RuntimeError(f'no make_plan service:\n{self.node.log()}')
        except BaseException:
            self.close()
            raise

    def log_mark(self) -> int:
        """Return the current length of the node's log (for ``wait_for_log(after=...)``)."""
        return len(self.node.log())

    def close(self) -> int | None:
        """Stop the node (SIGTERM) and the ROS side; return the node's exit code."""
        code = self.node.stop()
        self.ros.close()
        release_domain_id(self.domain_id)
        return code

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
