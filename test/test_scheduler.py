"""
The request scheduler in process: queue, workers, supersession, watchdog, shutdown, pacing.

The plan functions here are fakes that block on an event the test releases,
so every step is driven by the test (no sleeps as assertions); the waits have
generous timeouts only so that a bug fails the test instead of hanging it.
"""

from __future__ import annotations

from dataclasses import dataclass
import queue
import random
import threading
from typing import NamedTuple

import pytest

from aaco_planner.server.scheduler import GOAL_POSE
from aaco_planner.server.scheduler import MAKE_PLAN
from aaco_planner.server.scheduler import Request
from aaco_planner.server.scheduler import Scheduler

WAIT_S = 10.0  # only bounds a hang; never reached when the scheduler works


class Outcome(NamedTuple):
    code: str
    reason: str
    since: float


@dataclass(eq=False)
class FakeRequest(Request):
    """A request whose plan waits for ``gate`` (set by the test) unless asked to stop."""

    gate: threading.Event | None = None
    obeys_stop: bool = True
    name: str = ''


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


class Harness:
    """A scheduler over fake plan, answer and fail functions that record everything."""

    def __init__(self, workers: int = 1, max_queued: int = 2, **kwargs) -> None:
        self.answers: list[tuple[FakeRequest, Outcome]] = []
        self.started: queue.Queue[FakeRequest] = queue.Queue()
        self.after_plan_calls = 0
        self.made: list[FakeRequest] = []
        self.scheduler = Scheduler(self.plan, self.answer, self.fail, workers=workers,
                                   max_queued=max_queued, after_plan=self.after_plan, **kwargs)
        self.scheduler.start(name='test-plan')

    def plan(self, request: FakeRequest, should_stop) -> Outcome:
        self.started.put(request)
        if request.gate is not None:
            while not request.gate.wait(0.005):
                if request.obeys_stop and should_stop():
                    return Outcome(request.cancel_code or 'cancelled', 'stopped',
                                   request.started)
        return Outcome('success', f'planned {request.name}', request.started)

    def answer(self, request: FakeRequest, outcome: Outcome) -> None:
        self.answers.append((request, outcome))

    def fail(self, request: FakeRequest, code: str, reason: str, since: float) -> Outcome:
        return Outcome(code, reason, since)

    def after_plan(self) -> None:
        self.after_plan_calls += 1

    def request(self, source: str = GOAL_POSE, name: str = '', blocked: bool = True,
                obeys_stop: bool = True) -> FakeRequest:
        gate = threading.Event() if blocked else None
        self.made.append(FakeRequest(source, gate=gate, obeys_stop=obeys_stop, name=name))
        return self.made[-1]

    def wait_started(self, request: FakeRequest) -> None:
        got = self.started.get(timeout=WAIT_S)
        assert got is request, f'{got.name} started, expected {request.name}'

    def outcome(self, request: FakeRequest) -> Outcome:
        assert request.done.wait(WAIT_S), f'{request.name} was never answered'
        codes = [outcome for answered, outcome in self.answers if answered is request]
        assert len(codes) == 1, f'{request.name} answered {len(codes)} times: {codes}'
        return codes[0]

    def close(self) -> None:
        self.scheduler.cancel_all()
        self.scheduler.finish_running(0.0)
        assert self.scheduler.join(WAIT_S)


@pytest.fixture
def harness():
    made = []

    def make(**kwargs) -> Harness:
        made.append(Harness(**kwargs))
        return made[-1]

    yield make
    for h in made:
        for request in h.made:
            if request.gate is not None:
                request.gate.set()
        h.close()


def test_a_request_is_planned_and_answered_once(harness):
    h = harness()
    request = h.request(MAKE_PLAN, blocked=False)
    h.scheduler.submit(request)
    assert h.outcome(request).code == 'success'
    assert request.started is not None and request.started >= request.received
    h.close()
    state = h.scheduler.state()
    assert (state.served, state.refused, state.queued, state.running) == (1, 0, 0, 0)
    assert h.after_plan_calls == 1


def test_a_full_queue_refuses_with_busy_at_once(harness):
    h = harness(workers=1, max_queued=1)
    running, queued = h.request(MAKE_PLAN, 'running'), h.request(MAKE_PLAN, 'queued')
    h.scheduler.submit(running)
    h.wait_started(running)
    h.scheduler.submit(queued)
    extra = h.request(MAKE_PLAN, 'extra')
    h.scheduler.submit(extra)
    # Refused before submit returned: no worker was needed for the answer.
    assert extra.done.is_set()
    busy = h.outcome(extra)
    assert busy.code == 'busy' and 'max_queued_plans = 1' in busy.reason
    assert h.scheduler.state()[:2] == (1, 1)
    running.gate.set()
    queued.gate.set()
    assert h.outcome(running).code == 'success'
    assert h.outcome(queued).code == 'success'
    h.close()
    assert h.scheduler.state().served == 2 and h.scheduler.state().refused == 1


def test_a_new_goal_supersedes_the_queued_and_the_running_goals(harness):
    h = harness(workers=1, max_queued=2)
    first, second, newest = (h.request(GOAL_POSE, name) for name in ('first', 'second', 'new'))
    h.scheduler.submit(first)
    h.wait_started(first)
    h.scheduler.submit(second)
    h.scheduler.submit(newest)
    superseded = h.outcome(second)
    assert superseded.code == 'superseded' and 'before it started' in superseded.reason
    assert first.cancel_code == 'superseded'
    assert h.outcome(first).code == 'superseded'  # it stopped when asked
    h.wait_started(newest)
    assert newest.cancel_code is None
    newest.gate.set()
    assert h.outcome(newest).code == 'success'
    h.close()
    state = h.scheduler.state()
    assert (state.served, state.refused) == (1, 2)


def test_make_plan_is_never_superseded(harness):
    h = harness(workers=1, max_queued=3)
    running, queued = h.request(MAKE_PLAN, 'running'), h.request(MAKE_PLAN, 'queued')
    h.scheduler.submit(running)
    h.wait_started(running)
    h.scheduler.submit(queued)
    goal = h.request(GOAL_POSE, 'goal')
    h.scheduler.submit(goal)
    assert running.cancel_code is None and not queued.done.is_set()
    for request in (running, queued, goal):
        request.gate.set()
    assert [h.outcome(r).code for r in (running, queued, goal)] == ['success'] * 3


def test_a_goal_replaces_a_queued_goal_even_when_the_queue_is_full(harness):
    h = harness(workers=1, max_queued=1)
    running, queued = h.request(MAKE_PLAN, 'running'), h.request(GOAL_POSE, 'queued')
    h.scheduler.submit(running)
    h.wait_started(running)
    h.scheduler.submit(queued)
    newest = h.request(GOAL_POSE, 'new')
    h.scheduler.submit(newest)
    assert h.outcome(queued).code == 'superseded'
    assert not newest.done.is_set()  # queued, not refused
    running.gate.set()
    newest.gate.set()
    assert h.outcome(newest).code == 'success'


def test_cancel_all_answers_queued_and_running_and_refuses_new_requests(harness):
    h = harness(workers=1, max_queued=2)
    running, queued = h.request(MAKE_PLAN, 'running'), h.request(MAKE_PLAN, 'queued')
    h.scheduler.submit(running)
    h.wait_started(running)
    h.scheduler.submit(queued)
    h.scheduler.cancel_all()
    assert queued.done.is_set() and h.outcome(queued).code == 'cancelled'
    assert running.cancel_code == 'cancelled'
    assert h.outcome(running).code == 'cancelled'  # it stopped when asked
    late = h.request(GOAL_POSE, 'late')
    h.scheduler.submit(late)
    assert late.done.is_set()
    assert h.outcome(late) == ('cancelled', 'the node is shutting down', late.received)
    assert h.scheduler.join(WAIT_S)
    state = h.scheduler.state()
    assert (state.served, state.refused) == (0, 3)


def test_finish_running_answers_a_plan_that_does_not_stop_and_drops_its_result(harness):
    h = harness(workers=1, max_queued=1)
    stuck = h.request(MAKE_PLAN, 'stuck', obeys_stop=False)
    h.scheduler.submit(stuck)
    h.wait_started(stuck)
    h.scheduler.cancel_all()
    h.scheduler.finish_running(0.0)
    outcome = h.outcome(stuck)
    assert outcome.code == 'cancelled' and 'did not stop in time' in outcome.reason
    stuck.gate.set()  # its plan returns now: that late result must be dropped
    assert h.scheduler.join(WAIT_S)
    assert h.outcome(stuck) == outcome and h.scheduler.running() == 0


def test_finish_running_returns_once_the_plans_stopped(harness):
    h = harness(workers=2, max_queued=0)
    plans = [h.request(MAKE_PLAN, f'plan {i}') for i in range(2)]
    for request in plans:
        h.scheduler.submit(request)
    h.started.get(timeout=WAIT_S)
    h.started.get(timeout=WAIT_S)
    h.scheduler.cancel_all()
    h.scheduler.finish_running(WAIT_S)  # they obey the stop: no "did not stop" answer
    for request in plans:
        assert h.outcome(request) == ('cancelled', 'stopped', request.started)


def _call_in_thread(scheduler: Scheduler, request: Request) -> tuple[threading.Thread, list]:
    result = []
    thread = threading.Thread(target=lambda: result.append(scheduler.call(request, poll_s=0.005)))
    thread.start()
    return thread, result


def test_the_watchdog_answers_timeout_after_budget_and_grace_and_drops_the_late_result(
        harness):
    clock = FakeClock()
    h = harness(workers=1, max_queued=1, budget_s=lambda: 1.0, grace_s=0.3, clock=clock,
                sleep=clock.sleep)
    stuck = h.request(MAKE_PLAN, 'stuck', obeys_stop=False)
    thread, result = _call_in_thread(h.scheduler, stuck)
    h.wait_started(stuck)
    clock.now += 1.25  # within budget + grace: nothing happens
    h.scheduler.check_overrun(stuck)
    assert not stuck.done.is_set() and stuck.cancel_code is None
    clock.now += 0.1  # beyond it: the waiting caller is answered
    thread.join(WAIT_S)
    assert not thread.is_alive()
    assert result[0].code == 'timeout' and result[0].since == stuck.started
    assert 'max_planning_time = 1 s ran out' in result[0].reason
    assert stuck.cancel_code == 'timeout'
    stuck.gate.set()
    h.close()
    assert h.outcome(stuck) is result[0]  # the worker's success was dropped
    assert h.scheduler.state().served == 1


def test_no_watchdog_without_a_budget_or_before_the_plan_starts(harness):
    clock = FakeClock()
    budget = [0.0]
    h = harness(workers=1, max_queued=1, budget_s=lambda: budget[0], clock=clock)
    running, queued = h.request(MAKE_PLAN, 'running'), h.request(MAKE_PLAN, 'queued')
    h.scheduler.submit(running)
    h.wait_started(running)
    h.scheduler.submit(queued)
    clock.now += 1000.0
    h.scheduler.check_overrun(running)  # no budget
    budget[0] = 1.0
    h.scheduler.check_overrun(queued)  # not started: waiting is not planning
    assert not running.done.is_set() and not queued.done.is_set()
    # A budget set now applies to the running plan, with the grace counted from now (issue
    # 20: the plan gets the time to return its best path so far).
    h.scheduler.check_overrun(running)
    assert not running.done.is_set()
    clock.now += 0.35
    h.scheduler.check_overrun(running)
    assert h.outcome(running).code == 'timeout'


def test_answers_of_calls_are_paced(harness):
    clock = FakeClock()
    h = harness(workers=1, max_queued=1, reply_spacing_s=0.01, clock=clock, sleep=clock.sleep)
    assert h.scheduler.call(h.request(MAKE_PLAN, blocked=False)).code == 'success'
    assert clock.sleeps == []
    assert h.scheduler.call(h.request(MAKE_PLAN, blocked=False)).code == 'success'
    assert clock.sleeps == [pytest.approx(0.01)]
    clock.now += 1.0  # long after the last answer: no wait
    assert h.scheduler.call(h.request(MAKE_PLAN, blocked=False)).code == 'success'
    assert len(clock.sleeps) == 1
    assert h.scheduler.open_calls() == 0


def test_a_failing_plan_function_is_answered_internal_error_and_the_worker_lives(harness):
    h = harness(workers=1, max_queued=1)

    def broken(request, should_stop):
        raise RuntimeError('a bug')

    h.scheduler._plan = broken
    first = h.request(MAKE_PLAN, blocked=False)
    h.scheduler.submit(first)
    assert h.outcome(first).code == 'internal_error' and 'a bug' in h.outcome(first).reason
    h.scheduler._plan = h.plan
    second = h.request(MAKE_PLAN, blocked=False)
    h.scheduler.submit(second)
    assert h.outcome(second).code == 'success'


def test_a_failing_answer_function_still_wakes_the_caller(harness):
    h = harness(workers=1, max_queued=1)

    def broken(request, outcome):
        raise RuntimeError('cannot publish')

    h.scheduler._answer = broken
    outcome = h.scheduler.call(h.request(MAKE_PLAN, blocked=False))
    assert outcome.code == 'success'


def test_every_request_of_a_burst_is_answered_exactly_once(harness):
    h = harness(workers=2, max_queued=3)
    rng = random.Random(7)
    requests = [h.request(rng.choice((GOAL_POSE, MAKE_PLAN)), f'r{i}', blocked=rng.random() < 0.5)
                for i in range(200)]

    def submit(part):
        for request in part:
            h.scheduler.submit(request)
            if request.gate is not None and rng.random() < 0.7:
                request.gate.set()

    threads = [threading.Thread(target=submit, args=(requests[i::4],)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(WAIT_S)
    h.scheduler.cancel_all()
    h.scheduler.finish_running(WAIT_S)
    assert h.scheduler.join(WAIT_S)
    codes = [h.outcome(request).code for request in requests]
    assert set(codes) <= {'success', 'busy', 'superseded', 'cancelled'}
    state = h.scheduler.state()
    assert state.served + state.refused == len(requests) == len(h.answers)
    assert state.served == codes.count('success')
    assert (state.queued, state.running) == (0, 0)


@pytest.mark.parametrize('workers, max_queued', [(0, 1), (1, -1)])
def test_bad_sizes_are_refused(workers, max_queued):
    with pytest.raises(ValueError):
        Scheduler(lambda r, s: None, lambda r, o: None, lambda r, c, m, t: None,
                  workers=workers, max_queued=max_queued)
