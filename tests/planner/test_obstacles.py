from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.world.obstacles import (
    DynamicObstacles,
    DynamicObstacleSpec,
    positions_at,
    velocities_at,
)

SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def _pos(spec: DynamicObstacleSpec, t: float) -> tuple[float, float]:
    p = positions_at([spec], t)
    assert p.shape == (1, 2)
    return float(p[0, 0]), float(p[0, 1])


def _vel(spec: DynamicObstacleSpec, t: float) -> tuple[float, float]:
    v = velocities_at([spec], t)
    assert v.shape == (1, 2)
    return float(v[0, 0]), float(v[0, 1])


@pytest.mark.parametrize(
    ("t", "xy", "vxy"),
    [
        (0.0, (0.0, 0.0), (0.5, 0.0)),
        (1.0, (0.5, 0.0), (0.5, 0.0)),
        (2.0, (1.0, 0.0), (0.0, 0.5)),
        (3.0, (1.0, 0.5), (0.0, 0.5)),
        (5.0, (0.5, 1.0), (-0.5, 0.0)),
        (7.0, (0.0, 0.5), (0.0, -0.5)),  # closing segment back to the first waypoint
        (8.0, (0.0, 0.0), (0.5, 0.0)),  # one period
        (8.0 * 3 + 3.0, (1.0, 0.5), (0.0, 0.5)),
        (-1.0, (0.0, 0.5), (0.0, -0.5)),  # negative time runs the cycle backwards
    ],
)
def test_loop_square(t: float, xy: tuple[float, float], vxy: tuple[float, float]) -> None:
    spec = DynamicObstacleSpec(0.2, SQUARE, speed=0.5, loop=True)
    assert spec.period == pytest.approx(8.0)
    assert _pos(spec, t) == pytest.approx(xy, abs=1e-12)
    assert _vel(spec, t) == pytest.approx(vxy, abs=1e-12)


@pytest.mark.parametrize(
    ("t", "xy", "vxy"),
    [
        (0.0, (0.0, 0.0), (0.5, 0.0)),
        (3.0, (1.0, 0.5), (0.0, 0.5)),
        (5.0, (0.5, 1.0), (-0.5, 0.0)),
        (6.0, (0.0, 1.0), (-0.5, 0.0)),  # far end (turning point)
        (7.0, (0.5, 1.0), (0.5, 0.0)),  # coming back along the same polyline
        (9.0, (1.0, 0.5), (0.0, -0.5)),
        (11.0, (0.5, 0.0), (-0.5, 0.0)),
        (12.0, (0.0, 0.0), (0.5, 0.0)),  # one period = 2 * length / speed
        (13.0, (0.5, 0.0), (0.5, 0.0)),
    ],
)
def test_bounce_square(t: float, xy: tuple[float, float], vxy: tuple[float, float]) -> None:
    spec = DynamicObstacleSpec(0.2, SQUARE, speed=0.5, loop=False)
    assert spec.period == pytest.approx(12.0)
    assert _pos(spec, t) == pytest.approx(xy, abs=1e-12)
    assert _vel(spec, t) == pytest.approx(vxy, abs=1e-12)


def test_two_waypoints_loop_and_bounce_agree() -> None:
    a = DynamicObstacleSpec(0.3, ((1.0, 1.0), (4.0, 5.0)), speed=1.0, loop=True)
    b = DynamicObstacleSpec(0.3, ((1.0, 1.0), (4.0, 5.0)), speed=1.0, loop=False)
    for t in np.linspace(-3.0, 23.0, 53):
        np.testing.assert_allclose(_pos(a, t), _pos(b, t), atol=1e-12)
    assert _pos(a, 2.5) == pytest.approx((2.5, 3.0))
    assert _pos(a, 7.5) == pytest.approx((2.5, 3.0))
    assert _vel(a, 2.5) == pytest.approx((0.6, 0.8))
    assert _vel(a, 7.5) == pytest.approx((-0.6, -0.8))


@pytest.mark.parametrize(
    "spec",
    [
        DynamicObstacleSpec(0.2, ((2.0, 3.0),), speed=1.0),
        DynamicObstacleSpec(0.2, SQUARE, speed=0.0),
        DynamicObstacleSpec(0.2, ((2.0, 3.0), (2.0, 3.0)), speed=1.0, loop=False),
    ],
)
def test_stationary(spec: DynamicObstacleSpec) -> None:
    first = spec.waypoints[0]
    for t in (0.0, 1.3, 100.0, -5.0):
        assert _pos(spec, t) == first
        assert _vel(spec, t) == (0.0, 0.0)
    assert spec.period == math.inf


def test_duplicate_waypoints_are_skipped() -> None:
    spec = DynamicObstacleSpec(0.2, ((0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.0, 1.0)), 1.0, False)
    assert _pos(spec, 1.0) == pytest.approx((1.0, 0.0))
    assert _pos(spec, 1.5) == pytest.approx((1.0, 0.5))
    assert _vel(spec, 1.0) == pytest.approx((0.0, 1.0))


def test_position_is_pure_function_of_time() -> None:
    spec = DynamicObstacleSpec(0.2, SQUARE, speed=0.7, loop=False)
    times = [5.0, 0.1, 3.3, 5.0, 100.0, 0.1]
    first = {t: _pos(spec, t) for t in times}
    for t in reversed(times):
        assert _pos(spec, t) == first[t]


@given(
    t=st.floats(-100, 100),
    speed=st.floats(0.01, 3.0),
    loop=st.booleans(),
)
def test_moves_at_constant_speed_along_path(t: float, speed: float, loop: bool) -> None:
    spec = DynamicObstacleSpec(0.1, ((0.0, 0.0), (2.0, 0.0), (2.0, 1.5), (-1.0, 3.0)), speed, loop)
    vx, vy = _vel(spec, t)
    assert math.hypot(vx, vy) == pytest.approx(speed)
    # Small steps cover at most speed * dt (equality away from corners).
    dt = 1e-3
    x0, y0 = _pos(spec, t)
    x1, y1 = _pos(spec, t + dt)
    assert math.hypot(x1 - x0, y1 - y0) <= speed * dt * (1 + 1e-6)


def test_spec_normalises_inputs() -> None:
    spec = DynamicObstacleSpec(1, np.array([[0, 1], [2, 3]]), speed=2)  # type: ignore[arg-type]
    assert spec.waypoints == ((0.0, 1.0), (2.0, 3.0))
    assert isinstance(spec.radius, float)
    assert isinstance(spec.waypoints[0][0], float)
    assert spec == DynamicObstacleSpec(1.0, ((0.0, 1.0), (2.0, 3.0)), 2.0)
    assert hash(spec) == hash(DynamicObstacleSpec(1.0, ((0.0, 1.0), (2.0, 3.0)), 2.0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"radius": 0.0}, "radius"),
        ({"radius": -1.0}, "radius"),
        ({"radius": math.nan}, "radius"),
        ({"speed": -0.1}, "speed"),
        ({"speed": math.inf}, "speed"),
        ({"waypoints": ()}, "waypoints"),
        ({"waypoints": ((0.0, 0.0), (1.0,))}, r"waypoints\[1\]"),
        ({"waypoints": ((0.0, math.nan),)}, r"waypoints\[0\]\[1\]"),
        ({"waypoints": ((0.0, "a"),)}, r"waypoints\[0\]\[1\]"),
        ({"waypoints": 5}, "waypoints"),
    ],
)
def test_spec_validation(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"radius": 0.2, "waypoints": ((0.0, 0.0),), "speed": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        DynamicObstacleSpec(**args)  # type: ignore[arg-type]


def test_non_finite_time_is_rejected() -> None:
    spec = DynamicObstacleSpec(0.2, SQUARE, speed=1.0)
    with pytest.raises(ValueError, match="time"):
        positions_at([spec], math.nan)


def test_empty_specs() -> None:
    assert positions_at([], 1.0).shape == (0, 2)
    assert velocities_at([], 1.0).shape == (0, 2)
    obs = DynamicObstacles()
    assert len(obs) == 0
    assert obs.radii.shape == (0,)
    assert obs.positions(0.0).shape == (0, 2)


def test_collection() -> None:
    a = DynamicObstacleSpec(0.2, SQUARE, speed=0.5)
    b = DynamicObstacleSpec(0.4, ((5.0, 5.0),), speed=0.0)
    obs = DynamicObstacles([a])
    obs2 = obs.with_added(b)
    assert len(obs) == 1  # unchanged
    assert len(obs2) == 2
    assert list(obs2) == [a, b]
    assert obs2[1] is b
    np.testing.assert_array_equal(obs2.radii, [0.2, 0.4])
    assert not obs2.radii.flags.writeable
    np.testing.assert_allclose(obs2.positions(3.0), [[1.0, 0.5], [5.0, 5.0]])
    np.testing.assert_allclose(obs2.velocities(3.0), [[0.0, 0.5], [0.0, 0.0]])
    assert len(obs2.cleared()) == 0
    assert len(obs2) == 2
    assert list(obs2.with_removed(0)) == [b]
    with pytest.raises(TypeError):
        DynamicObstacles([object()])  # type: ignore[list-item]
