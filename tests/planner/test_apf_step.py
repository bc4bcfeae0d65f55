"""The controller's one-call geometry (apf_step.guard_geometry) equals the separate steps.

``ApfController._path_geometry`` (one compiled call) must give, bit for bit, what the
public step-by-step methods give: :meth:`lookahead_point` (progress, carrot distance,
target), :meth:`field_state`, :meth:`forces_at` and the footprint clearance of the nearest
point, over random paths, poses, laser points, footprints and field settings.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from planner.config.params import Params, with_values
from planner.control.apf import beam_weights
from planner.control.collision import footprint_clearance
from planner.control.command_step import apf_command
from planner.control.controller import ApfController
from planner.types import Pose2D, Twist2D


def _bits(a: object) -> bytes:
    return np.asarray(a, dtype=np.float64).tobytes()


def _bits_of(a: object) -> object:
    """A comparable image of a step output: bits of floats and arrays, recursively."""
    if isinstance(a, tuple):
        return tuple(_bits_of(x) for x in a)
    if dataclasses.is_dataclass(a):
        return tuple(_bits_of(getattr(a, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, float | np.ndarray):
        return _bits(a)
    return a


def _controllers(rng: np.random.Generator, goal_factor: str, polygon: bool):  # noqa: ANN202
    values = {
        "apf_local.goal_factor": goal_factor,
        "apf_local.visible_lookahead": bool(rng.random() < 0.7),
        "apf_local.adaptive_rho0": bool(rng.random() < 0.7),
        "apf_local.lookahead": float(rng.uniform(0.3, 1.5)),
        "apf_local.rho0": float(rng.uniform(0.2, 1.0)),
        "apf_local.rep_gain": float(rng.uniform(0.05, 2.0)),
        "apf_local.att_gain": float(rng.uniform(0.5, 2.0)),
        "apf_local.use_cost_regulated_linear_velocity_scaling": bool(rng.random() < 0.8),
        "apf_local.use_velocity_scaled_lookahead_dist": bool(rng.random() < 0.3),
        "apf_local.lookahead_time": float(rng.uniform(0.3, 2.0)),
    }
    if polygon:
        values["apf_local.footprint"] = "[[0.2, 0.15], [-0.15, 0.15], [-0.15, -0.15], [0.2, -0.15]]"
    p = with_values(Params(), values)
    return [ApfController(p.local_planner, p.robot) for _ in range(2)]


@pytest.mark.parametrize("goal_factor", ["off", "exp", "ge_cui"])
@pytest.mark.parametrize("polygon", [False, True])
def test_path_geometry_equals_the_separate_steps(goal_factor: str, polygon: bool) -> None:
    rng = np.random.default_rng(7 + 3 * polygon + {"off": 0, "exp": 1, "ge_cui": 2}[goal_factor])
    for case in range(60):
        fast, ref = _controllers(rng, goal_factor, polygon)
        n = int(rng.integers(2, 12))
        path = np.cumsum(rng.normal(scale=0.6, size=(n, 2)), axis=0)
        if rng.random() < 0.2:
            path[1] = path[0]  # a repeated vertex (zero-length segment)
        clearance = rng.uniform(0.1, 1.0, size=n) if rng.random() < 0.8 else None
        for c in (fast, ref):
            c.set_plan(path, goal=path[-1], clearance=clearance)
        if rng.random() < 0.3:
            for c in (fast, ref):
                c.boost_lookahead(0.0, 5.0, 2.0, 0.3)
        for step in range(12):
            k = int(rng.integers(0, n))
            pose = Pose2D(
                float(path[k, 0] + rng.normal(scale=0.3)),
                float(path[k, 1] + rng.normal(scale=0.3)),
                float(rng.uniform(-math.pi, math.pi)),
            )
            m = int(rng.integers(0, 80))
            pts = np.array([pose.x, pose.y]) + rng.normal(scale=0.8, size=(m, 2))
            w = beam_weights(2 * math.pi / 360, m)
            t = float(step) * 0.5
            # the line of sight against a subset (the laser hits without the movers' rims)
            sight = pts[: int(rng.integers(0, m + 1))] if rng.random() < 0.3 else pts
            speed = float(rng.uniform(0.0, 2.0))
            # the one-call step (geometry and command) on a copy of the controller's state
            twin = copy.deepcopy(fast)
            velocity = Twist2D(speed, float(rng.uniform(-1.0, 1.0)))
            twin.prev = velocity
            state = twin._command_state(velocity, None, 0.05)
            step_out = twin._path_geometry(pose, t, pts, w, sight=sight, speed=speed, command=state)
            target, field, forces, nearest, none = fast._path_geometry(
                pose, t, pts, w, sight=sight, speed=speed
            )
            assert none is None
            assert fast.tracker is not None
            total = forces.total
            command = apf_command(
                pose.x, pose.y, pose.theta, float(fast.goal[0]), float(fast.goal[1]),
                float(total[0]), float(total[1]), float(target[0]), float(target[1]),
                nearest, fast.tracker.length - fast.tracker.progress_s, *state,
                *fast._constants()[1],
            )  # fmt: skip
            assert step_out[4] is not None
            for a, b in zip((*step_out[:4], step_out[4]), (target, field, forces, nearest, command),
                            strict=True):  # fmt: skip
                assert _bits_of(a) == _bits_of(b)
            r_target = ref.lookahead_point(pose, t, sight, speed=speed)
            r_field = ref.field_state(t)
            r_forces = ref.forces_at(np.array([pose.x, pose.y]), r_target, pts, w, t_now=t)
            r_nearest = (
                footprint_clearance(pose, pts, radius=ref.body_radius, polygon=ref.body_polygon)
                if ref.regulation.use_proximity
                else math.inf
            )
            where = f"case {case} step {step}"
            assert fast.tracker is not None and ref.tracker is not None
            assert _bits(fast.tracker.progress_s) == _bits(ref.tracker.progress_s), where
            assert _bits(fast.carrot_distance) == _bits(ref.carrot_distance), where
            assert _bits(target) == _bits(r_target), where
            for name in r_field.__dataclass_fields__:
                a, b = getattr(field, name), getattr(r_field, name)
                assert (
                    type(a) is type(b) and _bits(a) == _bits(b) if name != "goal_factor" else a == b
                ), where
            for a, b in zip(
                (forces.attractive, forces.repulsive, forces.total),
                (r_forces.attractive, r_forces.repulsive, r_forces.total),
                strict=True,
            ):
                assert _bits(a) == _bits(b), where
            assert _bits(nearest) == _bits(r_nearest), where
