"""The controller's compiled field (apf._field_at) equals the Python arithmetic it replaced."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.control.apf import FieldState, beam_weights, field_forces, repulsive_force_at


def _reference(xy, target, obstacles, weights, field):  # noqa: ANN001, ANN202
    """The scalar path of field_forces as it was in Python."""
    q = np.asarray(xy, dtype=np.float64)
    t = np.asarray(target, dtype=np.float64)
    dx = float(t[0] - q[0])
    dy = float(t[1] - q[1])
    dist = math.hypot(dx, dy)
    conic = field.conic_distance
    k = field.att_gain * (conic / dist if dist > conic else 1.0)
    att = np.array([k * dx, k * dy])
    rep = repulsive_force_at(
        q,
        obstacles,
        eta=field.rep_gain,
        rho0=field.rho0,
        weights=weights,
        goal=field.goal,
        goal_factor=field.goal_factor,
        alpha_goal=field.alpha_goal,
        ge_cui_n=field.ge_cui_n,
    )
    rep = np.asarray(rep * field.rep_scale)
    tot = att + rep
    n = math.hypot(tot[0], tot[1])
    if n > field.max_force:
        tot = tot * (field.max_force / n)
    return att, rep, tot


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64)))


@pytest.mark.parametrize("goal_factor", ["off", "exp", "ge_cui"])
def test_compiled_field_equals_the_python_arithmetic(goal_factor: str) -> None:
    rng = np.random.default_rng({"off": 1, "exp": 2, "ge_cui": 3}[goal_factor])
    for _ in range(4000):
        q = rng.uniform(-2, 2, size=2)
        m = int(rng.integers(0, 60))
        pts = q + rng.normal(scale=0.5, size=(m, 2))
        if m and rng.random() < 0.1:
            pts[0] = q  # a point on the robot (MIN_RHO)
        goal = q if rng.random() < 0.05 else q + rng.normal(scale=0.4, size=2)
        field = FieldState(
            goal=goal,
            att_gain=float(rng.uniform(0.5, 3)),
            conic_distance=float(rng.uniform(0.2, 2)),
            rep_gain=float(rng.choice([0.0, rng.uniform(0.1, 20)])),
            rho0=float(rng.uniform(0.1, 1.0)),
            rep_scale=float(rng.choice([1.0, rng.uniform(0, 1)])),
            goal_factor=goal_factor,  # type: ignore[arg-type]
            alpha_goal=float(rng.uniform(0.5, 4)),
            ge_cui_n=float(rng.choice([2.0, rng.uniform(0.5, 3)])),
            max_force=float(rng.uniform(0.5, 5)),
        )
        target = rng.uniform(-3, 3, size=2)
        w = beam_weights(float(rng.uniform(0.001, 0.05)), m)
        got = field_forces(q, target, pts, w, field)
        exp = _reference(q, target, pts, w, field)
        assert _same(got.attractive, exp[0])
        assert _same(got.repulsive, exp[1])
        assert _same(got.total, exp[2])


def test_a_bad_goal_factor_is_refused() -> None:
    field = FieldState(np.zeros(2), 1.0, 1.0, 1.0, 0.5, 1.0, "bad", 4.0, 2.0, 3.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="goal_factor"):
        field_forces(np.zeros(2), np.ones(2), np.ones((1, 2)), np.ones(1), field)
