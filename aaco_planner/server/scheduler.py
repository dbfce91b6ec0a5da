"""
The request scheduler: a bounded queue in front of a pool of planning workers.

A front end (the ROS node) wraps each call in a :class:`Request` and hands it
to :meth:`Scheduler.submit` (fire and forget, e.g. a ``goal_pose`` message) or
:meth:`Scheduler.call` (wait for the answer, e.g. a ``make_plan`` service
call).  The scheduler knows nothing of messages: it calls back into two
functions the front end gives it,

* ``plan(request, should_stop) -> outcome``, run on a worker thread, and
* ``answer(request, outcome)``, run exactly once per request by whoever
  answers it first (a worker, a refusal, a newer goal, the watchdog, the
  shutdown),

and builds refusals with ``fail(request, code, reason, since_s) -> outcome``.
An outcome is anything with a ``code`` attribute (the front end's own type).

Rules (the README's "Fleet" and "Shutdown"):

* at most ``max_queued`` requests wait beyond the ``workers`` running ones;
  one more is refused at once with code ``busy``;
* a new ``goal_pose`` request supersedes every queued ``goal_pose`` request
  (answered ``superseded`` at once) and asks the running ones to stop (they
  answer ``superseded`` when they do); ``make_plan`` requests are never
  superseded;
* :meth:`Scheduler.cancel_all` stops taking requests, answers the queued ones
  ``cancelled`` and asks the running ones to stop;
  :meth:`Scheduler.finish_running` answers those still running after a grace
  time (their late results are dropped);
* the watchdog of :meth:`Scheduler.call` answers ``timeout`` when a plan
  overruns ``budget_s()`` by more than ``grace_s`` (a stage that does not poll
  the stop flag), counted from the moment the budget ran out or was lowered
  below the time already spent; the late result is dropped;
* answers of :meth:`Scheduler.call` leave at least ``reply_spacing_s`` apart,
  and ``reply_spacing_per_call_s`` per open call when that is longer.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import logging
import threading
import time
from typing import Any, Callable, NamedTuple

__all__ = ['GOAL_POSE', 'MAKE_PLAN', 'REFUSED_CODES', 'Request', 'Scheduler', 'SchedulerState']

#: The source of a request from the goal topic: the newest one supersedes the others.
GOAL_POSE = 'goal_pose'
#: The source of a service request: never superseded.
MAKE_PLAN = 'make_plan'
#: Codes counted as refused, not served (``cancelled`` only while shutting down).
REFUSED_CODES = ('busy', 'superseded')

_SHUTTING_DOWN = 'the node is shutting down'
_log = logging.getLogger(__name__)


@dataclass(eq=False)
class Request:
    """
    One planning request on its way through the scheduler.

    Front ends subclass it to carry their own inputs (a dataclass with
    defaulted fields).

    Attributes
    ----------
    source : str
        :data:`GOAL_POSE` or :data:`MAKE_PLAN`.
    received : float
        The scheduler clock when it was submitted [s].
    started : float or None
        The scheduler clock when a worker took it (None while queued) [s].
    cancel_code : str or None
        ``superseded``, ``cancelled`` or ``timeout``: asks the running plan
        to stop, and names why.
    outcome : object or None
        The answer, set once by whoever answers first.
    snapshot : object or None
        Free for the plan function (e.g. the parameters the plan runs with).

    """

    source: str
    received: float = 0.0
    started: float | None = None
    cancel_code: str | None = None
    outcome: Any = None
    snapshot: Any = None
    #: The watchdog's last look at which the plan was within its budget [s] (None before).
    within_budget_at: float | None = None
    done: threading.Event = field(default_factory=threading.Event, repr=False)


class SchedulerState(NamedTuple):
    """The scheduler's counters at one moment (the 1 Hz status)."""

    queued: int
    running: int
    workers: int
    max_queued: int
    served: int
    refused: int


class Scheduler:
    """
    Queue requests for ``workers`` threads and answer every one exactly once.

    Parameters
    ----------
    plan : callable
        ``plan(request, should_stop) -> outcome`` plans one request on a
        worker; ``should_stop()`` turns true when the plan must stop.
    answer : callable
        ``answer(request, outcome)`` delivers an answer (report, publish); it
        should not raise (an exception is logged and the request counts as
        answered).
    fail : callable
        ``fail(request, code, reason, since_s) -> outcome`` builds a refusal;
        ``since_s`` is the clock value its time counts from.
    workers : int
        Worker threads (>= 1).
    max_queued : int
        Requests that may wait beyond the running ones (>= 0).
    budget_s : callable, optional
        Returns the current planning budget [s] (0: none), read on every
        watchdog look so that a change applies to running plans.
    grace_s : float, optional
        How far a plan may overrun its budget before the watchdog answers it
        with ``timeout`` [s].
    reply_spacing_s : float, optional
        Least time between two answers of :meth:`call` [s].
    reply_spacing_per_call_s : float, optional
        Least time between two answers per caller [s]: with many callers
        the spacing grows (see :meth:`reply_spacing_now_s`).
    reply_readers : callable, optional
        Returns how many clients read the answers (e.g. the service's
        clients); the callers are counted as the larger of it and the open
        calls.
    max_reply_spacing_s : float, optional
        The per-caller spacing is capped here [s] (a refusal must still leave
        soon); ``reply_spacing_s`` is not.
    after_plan : callable, optional
        Called on the worker after each plan is answered (e.g. give memory
        back to the system).
    clock : callable, optional
        Monotonic seconds (``time.perf_counter``); tests pass a fake.
    sleep : callable, optional
        Sleeps for the reply pacing (``time.sleep``); tests pass a fake.

    """

    def __init__(self, plan: Callable[[Request, Callable[[], bool]], Any],
                 answer: Callable[[Request, Any], None],
                 fail: Callable[[Request, str, str, float], Any], *,
                 workers: int, max_queued: int,
                 budget_s: Callable[[], float] = lambda: 0.0, grace_s: float = 0.3,
                 reply_spacing_s: float = 0.0, reply_spacing_per_call_s: float = 0.0,
                 reply_readers: Callable[[], int] | None = None,
                 max_reply_spacing_s: float = 0.05,
                 after_plan: Callable[[], None] | None = None,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if workers < 1:
            raise ValueError(f'workers must be >= 1, got {workers}')
        if max_queued < 0:
            raise ValueError(f'max_queued must be >= 0, got {max_queued}')
        self._plan, self._answer, self._fail = plan, answer, fail
        self._budget_s, self._after_plan = budget_s, after_plan
        self.workers, self.max_queued = workers, max_queued
        self.grace_s, self.reply_spacing_s = grace_s, reply_spacing_s
        self.reply_spacing_per_call_s = reply_spacing_per_call_s
        self._reply_readers = reply_readers
        self.max_reply_spacing_s = max_reply_spacing_s
        self._clock, self._sleep = clock, sleep
        self._queue: list[Request] = []
        self._running: set[Request] = set()
        self._cv = threading.Condition()
        # Guards the answer of each request and the counters.
        self._answer_lock = threading.Lock()
        self._served = self._refused = self._open_calls = 0
        self._reply_lock = threading.Lock()
        self._last_reply: float | None = None
        self._closing = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self, name: str = 'aaco-plan') -> None:
        """Start the worker threads (daemons named ``{name}-{i}``)."""
        self._threads = [threading.Thread(target=self._work, name=f'{name}-{i}', daemon=True)
                         for i in range(self.workers)]
        for thread in self._threads:
            thread.start()

    def join(self, timeout_s: float | None = None) -> bool:
        """Wait for the workers to end (after :meth:`cancel_all`); return whether they did."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        for thread in self._threads:
            thread.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
        return not any(thread.is_alive() for thread in self._threads)

    @property
    def closing(self) -> bool:
        """Tell whether :meth:`cancel_all` was called (no request is taken any more)."""
        return self._closing.is_set()

    def should_stop(self, request: Request) -> bool:
        """Tell whether the running plan of ``request`` must stop."""
        return request.cancel_code is not None or self._closing.is_set()

    # ------------------------------------------------------------------
    # Taking requests

    def submit(self, request: Request) -> None:
        """Queue ``request`` for a worker, or answer it at once with its refusal."""
        request.received = self._clock()
        superseded: list[Request] = []
        refusal = None
        with self._cv:
            if self._closing.is_set():
                refusal = ('cancelled', _SHUTTING_DOWN)
            else:
                is_goal = request.source == GOAL_POSE
                queued_goals = [q for q in self._queue if q.source == GOAL_POSE] if is_goal \
                    else []
                pending = len(self._queue) - len(queued_goals) + len(self._running)
                if pending >= self.max_queued + self.workers:
                    refusal = ('busy', f'{len(self._queue)} requests wait and '
                                       f'{len(self._running)} run (max_queued_plans = '
                                       f'{self.max_queued}, {self.workers} workers); '
                                       'try again later')
                else:
                    for queued in queued_goals:  # the robot only wants the latest goal
                        self._queue.remove(queued)
                        superseded.append(queued)
                    if is_goal:
                        for running in self._running:
                            if running.source == GOAL_POSE and running.cancel_code is None:
                                running.cancel_code = 'superseded'
                    self._queue.append(request)
                    self._cv.notify()
        for old in superseded:
            self.finish(old, self._fail(old, 'superseded',
                                        'superseded by a newer goal_pose before it started',
                                        old.received))
        if refusal is not None:
            self.finish(request, self._fail(request, *refusal, request.received))

    def call(self, request: Request, poll_s: float = 0.05) -> Any:
        """
        Submit ``request``, wait for its answer and return the outcome.

        While it waits, the watchdog (:meth:`check_overrun`) looks every
        ``poll_s`` seconds; the answer leaves paced (``reply_spacing_s``).
        """
        with self._answer_lock:
            self._open_calls += 1
        try:
            self.submit(request)
            while not request.done.wait(poll_s):
                self.check_overrun(request)
            self._pace_reply()
            return request.outcome
        finally:
            with self._answer_lock:
                self._open_calls -= 1

    def check_overrun(self, request: Request) -> None:
        """
        Answer ``request`` with ``timeout`` if it overran its budget by more than the grace.

        The grace counts from the moment the budget ran out: its end, or, for
        a budget lowered below the time the plan has already run, the last
        look that found the plan within its budget (about when it was
        lowered).  The plan gets the grace to return its best path so far.
        """
        started = request.started
        if started is None or request.done.is_set():
            return
        budget = self._budget_s()
        now = self._clock()
        if budget <= 0.0 or now - started <= budget:
            request.within_budget_at = now
            return
        ran_out = max(started + budget, request.within_budget_at or started)
        if now - ran_out <= self.grace_s:
            return
        # A stage that does not poll the stop flag: the caller is answered now, the worker
        # stops at its next poll and its late result is dropped.
        request.cancel_code = request.cancel_code or 'timeout'
        self.finish(request, self._fail(
            request, 'timeout', f'max_planning_time = {budget:g} s ran out and the plan did '
            f'not stop within {self.grace_s:g} s (a stage that does not poll the stop flag); '
            'answered without it', started))

    def reply_spacing_now_s(self) -> float:
        """
        Return the least time before the next answer of :meth:`call` [s].

        ``reply_spacing_s``, or ``reply_spacing_per_call_s`` for each caller
        (the open calls or the reply readers, whichever are more), whichever
        is longer: the more callers, the more readers take every answer and
        the longer each may take to drain.
        """
        with self._answer_lock:
            callers = self._open_calls
        if self._reply_readers is not None and self.reply_spacing_per_call_s > 0.0:
            try:
                callers = max(callers, int(self._reply_readers()))
            except Exception:  # noqa: B902 - pacing must not fail an answer
                _log.exception('counting the reply readers failed')
        return max(self.reply_spacing_s,
                   min(self.max_reply_spacing_s, self.reply_spacing_per_call_s * callers))

    def _pace_reply(self) -> None:
        # Every client's response reader receives every response and drops the others'
        # (measured with a minimal rclpy server on Fast DDS: a default-depth client that has
        # not taken its answer loses it once 10 other answers have arrived). A burst of
        # answers can overflow a default-depth (10) reader before its client takes its own:
        # spacing the answers, more with more callers, lets the clients drain their readers.
        with self._reply_lock:
            if self._last_reply is not None:
                wait = self._last_reply + self.reply_spacing_now_s() - self._clock()
                if wait > 0.0:
                    self._sleep(wait)
            self._last_reply = self._clock()

    # ------------------------------------------------------------------
    # Answering

    def finish(self, request: Request, outcome: Any) -> bool:
        """
        Answer ``request`` with ``outcome`` unless it was answered already.

        Returns
        -------
        bool
            True if this was the answer, False if a late one (dropped).

        """
        with self._answer_lock:
            if request.outcome is not None:
                return False
            request.outcome = outcome
            if outcome.code in REFUSED_CODES or (
                    outcome.code == 'cancelled' and self._closing.is_set()):
                self._refused += 1
            else:
                self._served += 1
        try:
            self._answer(request, outcome)
        except Exception:  # noqa: B902 - the caller must get its answer anyway
            _log.exception('the answer function failed')
        finally:
            request.done.set()
        return True

    def _work(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closing.is_set():
                    self._cv.wait()
                if self._closing.is_set():
                    return  # the queued requests are answered by cancel_all
                request = self._queue.pop(0)
                request.started = self._clock()
                self._running.add(request)
            try:
                outcome = self._plan(request, lambda request=request: self.should_stop(request))
            except Exception as exc:  # noqa: B902 - a plan function bug still gets an answer
                _log.exception('the plan function failed')
                outcome = self._fail(request, 'internal_error', repr(exc), request.started)
            finally:
                with self._cv:
                    self._running.discard(request)
                    self._cv.notify_all()
            self.finish(request, outcome)
            del outcome
            if self._after_plan is not None:
                self._after_plan()

    # ------------------------------------------------------------------
    # Shutting down and looking in

    def cancel_all(self, reason: str = _SHUTTING_DOWN) -> None:
        """Stop taking requests; answer the queued ones and stop the running ones (cancelled)."""
        self._closing.set()
        with self._cv:
            queued = list(self._queue)
            self._queue.clear()
            for running in self._running:
                if running.cancel_code is None:
                    running.cancel_code = 'cancelled'
            self._cv.notify_all()
        for request in queued:
            self.finish(request, self._fail(request, 'cancelled', reason, request.received))

    def finish_running(self, timeout_s: float, reason: str = _SHUTTING_DOWN) -> None:
        """Wait up to ``timeout_s`` for the running plans to stop; answer the rest as cancelled."""
        with self._cv:
            self._cv.wait_for(lambda: not self._running, timeout=max(0.0, timeout_s))
            late = list(self._running)
        for request in late:
            self.finish(request, self._fail(
                request, 'cancelled', f'{reason} (the plan did not stop in time; its result '
                'is dropped)', request.received))

    def running(self) -> int:
        """Return how many plans run now."""
        with self._cv:
            return len(self._running)

    def open_calls(self) -> int:
        """Return how many :meth:`call` callers still wait for (or are sending) their answer."""
        with self._answer_lock:
            return self._open_calls

    def state(self) -> SchedulerState:
        """Return the queue length, running plans and counters now."""
        with self._cv:
            queued, running = len(self._queue), len(self._running)
        with self._answer_lock:
            served, refused = self._served, self._refused
        return SchedulerState(queued, running, self.workers, self.max_queued, served, refused)
