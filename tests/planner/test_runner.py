"""Tests for planner.sim.runner.SimRunner: the background thread, commands, pause/step, errors."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from pathlib import Path

import pytest

from planner.config.params import with_value
from planner.errors import ParameterError
from planner.sim.runner import SimRunner
from planner.sim.scenario import Scenario, load_scenario
from planner.sim.simulator import Simulator
from planner.types import Pose2D

SCEN = Path(__file__).resolve().parents[2] / "maps" / "scenarios"
TIMEOUT = 5.0


@pytest.fixture(scope="module")
def house() -> Scenario:
    return load_scenario(SCEN / "house.yaml")


@pytest.fixture(scope="module")
def wall_goal() -> Scenario:
    return load_scenario(SCEN / "wall_goal.yaml")


@pytest.fixture
def runners() -> Iterator[list[SimRunner]]:
    """Runners created by a test; stopped afterwards even if the test fails."""
    made: list[SimRunner] = []
    yield made
    for r in made:
        r.stop()


def wait_for(cond: Callable[[], bool], timeout: float = TIMEOUT) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return cond()


def sim_k(runner: SimRunner) -> int:
    """The simulator's step count, read on the simulation thread."""
    k: int = runner.call(lambda s: s.k).result(TIMEOUT)
    return k


def test_start_and_stop_join_the_thread(house: Scenario) -> None:
    r = SimRunner(house.make_simulator(), real_time_factor=1.0)
    assert not r.running
    assert r.start() is r
    assert r.running
    thread = r._thread
    assert thread is not None and thread.daemon and thread.is_alive()
    with pytest.raises(RuntimeError, match="already started"):
        r.start()
    r.stop()
    assert not thread.is_alive()
    assert not r.running
    # a command after stop is cancelled, not left hanging
    fut = r.reset()
    assert fut.cancelled()


def test_commands_return_futures(house: Scenario, runners: list[SimRunner]) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)
    fut = r.set_goal((3.0, -1.5))
    assert isinstance(fut, Future)
    assert fut.result(TIMEOUT) is None
    assert r.call(lambda s: tuple(s.goal)).result(TIMEOUT) == (3.0, -1.5)
    assert r.call(lambda s: 6 * 7).result(TIMEOUT) == 42
    changed = r.set_params(with_value(r.params, "apf_local.att_gain", 2.0)).result(TIMEOUT)
    assert changed == {"local_planner"}
    assert r.params.local_planner.att_gain == 2.0
    assert wait_for(lambda: r.latest().goal == (3.0, -1.5))


def test_invalid_params_propagate_through_the_future(
    house: Scenario, runners: list[SimRunner]
) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)
    p = r.params
    bad = dataclasses.replace(p, robot=dataclasses.replace(p.robot, max_vel_x=math.nan))
    fut = r.set_params(bad)
    with pytest.raises(ParameterError, match="apf_local.max_vel_x"):
        fut.result(TIMEOUT)
    assert isinstance(fut.exception(), ParameterError)
    assert r.params == p  # unchanged
    # the thread keeps serving
    assert r.step(2).result(TIMEOUT) is None
    assert sim_k(r) == 2


def test_exceptions_in_call_reach_the_caller(house: Scenario, runners: list[SimRunner]) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)

    def boom(_: Simulator) -> None:
        raise KeyError("nope")

    with pytest.raises(KeyError):
        r.call(boom).result(TIMEOUT)
    assert r.running
    assert r.call(lambda s: s.status).result(TIMEOUT) == "planning"


def test_pause_stops_stepping_and_resume_continues(
    house: Scenario, runners: list[SimRunner]
) -> None:
    r = SimRunner(house.make_simulator(), real_time_factor=5.0).start()
    runners.append(r)
    assert wait_for(lambda: r.latest().t > 0.2)
    r.pause().result(TIMEOUT)
    assert r.paused
    k0 = sim_k(r)
    t0 = r.latest().t
    time.sleep(0.3)
    assert sim_k(r) == k0
    assert r.latest().t == t0
    r.resume().result(TIMEOUT)
    assert not r.paused
    assert wait_for(lambda: r.latest().t > t0 + 0.2)


def test_step_n_while_paused_advances_exactly_n(house: Scenario, runners: list[SimRunner]) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)
    time.sleep(0.1)
    assert sim_k(r) == 0  # started paused
    r.step(7).result(TIMEOUT)
    assert sim_k(r) == 7
    r.step().result(TIMEOUT)
    assert sim_k(r) == 8
    assert wait_for(lambda: r.latest().step == 8)
    dt = r.params.local_planner.dt
    assert r.latest().t == pytest.approx(8 * dt)
    time.sleep(0.1)
    assert sim_k(r) == 8  # still paused


def test_real_time_factor_is_roughly_respected(house: Scenario, runners: list[SimRunner]) -> None:
    sim = house.make_simulator()
    sim.run(max_steps=1)  # plan (and load the compiled kernels) before timing
    r = SimRunner(sim, real_time_factor=10.0, paused=True).start()
    runners.append(r)
    t0 = r.call(lambda s: s.t).result(TIMEOUT)
    w0 = time.perf_counter()
    r.resume().result(TIMEOUT)
    time.sleep(0.5)
    r.pause().result(TIMEOUT)
    wall = time.perf_counter() - w0
    sim_dt = r.call(lambda s: s.t).result(TIMEOUT) - t0
    assert r.real_time_factor == 10.0
    assert 0.5 * 10.0 * wall <= sim_dt <= 1.3 * 10.0 * wall + 0.1, (sim_dt, wall)


def test_set_real_time_factor(house: Scenario) -> None:
    r = SimRunner(house.make_simulator())
    r.set_real_time_factor(3.0).result(TIMEOUT)
    assert r.real_time_factor == 3.0
    for bad in (0.0, -1.0, 2000.0, math.nan):
        with pytest.raises(ValueError, match="real-time factor"):
            r.set_real_time_factor(bad)


def test_exception_in_a_step_becomes_the_error_status(
    house: Scenario, runners: list[SimRunner], monkeypatch: pytest.MonkeyPatch
) -> None:
    sim = house.make_simulator()
    r = SimRunner(sim, paused=True).start()
    runners.append(r)

    def broken() -> None:
        raise RuntimeError("kaboom in the step")

    monkeypatch.setattr(sim, "_step", broken)
    r.step(3).result(TIMEOUT)
    assert wait_for(lambda: r.latest().status == "error")
    snap = r.latest()
    assert "RuntimeError" in snap.message and "kaboom in the step" in snap.message
    assert r.last_error is not None and "kaboom" in r.last_error
    assert r.running
    assert r.call(lambda s: s.status).result(TIMEOUT) == "error"
    # the thread keeps accepting commands: fix the step and reset
    monkeypatch.undo()
    r.reset().result(TIMEOUT)
    assert wait_for(lambda: r.latest().status == "planning")
    r.step(5).result(TIMEOUT)
    assert wait_for(lambda: r.latest().status == "running")
    assert sim_k(r) == 5


def test_exception_while_running_unpaused(
    house: Scenario, runners: list[SimRunner], monkeypatch: pytest.MonkeyPatch
) -> None:
    sim = house.make_simulator()
    r = SimRunner(sim, real_time_factor=5.0, paused=True).start()
    runners.append(r)

    def broken() -> None:
        raise ZeroDivisionError("divided")

    monkeypatch.setattr(sim, "_step", broken)
    r.resume().result(TIMEOUT)
    assert wait_for(lambda: r.latest().status == "error")
    assert "divided" in r.latest().message
    assert r.running
    monkeypatch.undo()
    r.reset().result(TIMEOUT)
    assert wait_for(lambda: r.latest().t > 0.1)


def test_latest_version_increments(house: Scenario, runners: list[SimRunner]) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)
    v0 = r.version
    r.step(1).result(TIMEOUT)
    assert wait_for(lambda: r.version > v0)
    v1 = r.version
    s1 = r.latest()
    time.sleep(0.1)  # nothing happens while paused: no new snapshot
    assert r.version == v1 and r.latest() is s1
    r.step(1).result(TIMEOUT)
    assert wait_for(lambda: r.version > v1)
    assert r.latest().step == s1.step + 1
    assert s1.step == 1  # the older snapshot is unchanged


def test_replace_simulator(house: Scenario, wall_goal: Scenario, runners: list[SimRunner]) -> None:
    r = SimRunner(house.make_simulator(), paused=True).start()
    runners.append(r)
    r.step(3).result(TIMEOUT)
    other = wall_goal.make_simulator()
    r.replace_simulator(other).result(TIMEOUT)
    assert wait_for(lambda: r.latest().goal == (5.3, 2.0))
    assert r.latest().step == 0
    assert r.call(lambda s: s is other).result(TIMEOUT)
    assert r.params is other.params
    r.step(2).result(TIMEOUT)
    assert other.k == 2


def test_runs_to_the_end_and_publishes_the_terminal_snapshot(
    wall_goal: Scenario, runners: list[SimRunner]
) -> None:
    r = SimRunner(wall_goal.make_simulator(), real_time_factor=200.0).start()
    runners.append(r)
    assert wait_for(lambda: r.latest().status == "reached", timeout=15.0)
    k = sim_k(r)
    time.sleep(0.1)
    assert sim_k(r) == k  # a finished run is not stepped further


def test_not_started_runner_applies_commands_synchronously(house: Scenario) -> None:
    r = SimRunner(house.make_simulator())
    fut = r.step(4)
    assert fut.done()
    assert r.latest().step == 4
    r.set_start(Pose2D(-3.5, -0.4, 0.0)).result(0)
    assert r.latest().step == 0
    assert r.latest().start == Pose2D(-3.5, -0.4, 0.0)


def test_step_listener_sees_every_step_and_a_failing_one_is_removed() -> None:
    from planner.sim.scenario import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[2] / "maps/scenarios/wall_goal.yaml")
    runner = SimRunner(sc.make_simulator(), paused=True)
    seen: list[int] = []
    runner.add_step_listener(lambda snap: seen.append(snap.step))

    def broken(snap: object) -> None:
        raise RuntimeError("listener bug")

    runner.add_step_listener(broken)
    runner.step(5)
    assert seen == [1, 2, 3, 4, 5]
    runner.step(2)
    assert seen[-2:] == [6, 7]  # the broken listener was dropped, the good one kept
    runner.remove_step_listener(seen.append)  # removing an unknown listener is harmless


def test_set_goal_with_a_ready_plan_does_not_plan_again() -> None:
    from planner.sim.scenario import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[2] / "maps/scenarios/house.yaml")
    sim = sc.make_simulator()
    for _ in range(3):
        sim.step()
    goal = (3.0, 2.0)
    plan = sim.planner.create_plan(sim.robot.pose, goal)
    version = sim.plan_version
    sim.set_goal(goal, plan=plan)
    assert sim.plan is plan and sim.plan_version == version + 1
    sim.step()
    assert sim.plan is plan  # no second planning for the same goal
    assert sim.pending_replan is None
