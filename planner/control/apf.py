"""Artificial potential field forces: the controller's (compiled, one point) and whole fields
(vectorised, what the studio draws), from one :class:`FieldState`.

Formulas (``rho`` distance from the robot centre to an obstacle point, ``rho0`` influence
distance, ``rho_g`` distance to the goal):

* attraction, quadratic then conic (Choset et al., *Principles of Robot Motion*, 4.1):
  ``F = k_att (q_t - q)`` within ``d*`` of the target, ``k_att d* unit(q_t - q)`` beyond;
* repulsion, Khatib (1986): ``F = eta (1/rho - 1/rho0) / rho^2 unit(q - p)`` for
  ``rho <= rho0``, summed over every laser point, each weighted by its beam's share of the
  full circle (``angle_increment / 2 pi``) so the field does not depend on the beam count;
* goal factors against GNRON (goal non-reachable with obstacles nearby):
  ``exp``: ``rep * (1 - exp(-alpha rho_g^2))`` (bounded engineering variant);
  ``ge_cui``: Ge & Cui (2000), ``U_rep' = U_rep rho_g^n``, so
  ``F1 = eta (1/rho - 1/rho0) rho_g^n / rho^2`` away from the obstacle and
  ``F2 = (n/2) eta (1/rho - 1/rho0)^2 rho_g^(n-1)`` towards the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

import planner.kernels as nb
from planner.control.pymath import py_hypot
from planner.types import as_points

GoalFactor = Literal["off", "exp", "ge_cui"]

#: Distances are floored at this (m) so a point on the robot centre cannot divide by zero.
MIN_RHO = 1e-3


def attractive_force(
    q: ArrayLike, target: ArrayLike, *, k_att: float, conic_distance: float
) -> NDArray[np.float64]:
    """Attraction at positions ``q`` (..., 2) towards ``target`` (2,), metres -> force (..., 2)."""
    p = np.asarray(q, dtype=np.float64)
    d = np.asarray(target, dtype=np.float64) - p
    dist = np.hypot(d[..., 0], d[..., 1])[..., None]
    scale = np.where(dist > conic_distance, conic_distance / np.maximum(dist, 1e-12), 1.0)
    return np.asarray(k_att * d * scale, dtype=np.float64)


def repulsive_force(
    q: ArrayLike,
    points: ArrayLike,
    *,
    eta: float,
    rho0: float,
    weights: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    goal_factor: GoalFactor = "off",
    alpha_goal: float = 4.0,
    ge_cui_n: float = 2.0,
) -> NDArray[np.float64]:
    """Summed Khatib repulsion at positions ``q`` (..., 2) from obstacle ``points`` (M, 2).

    Args:
        q: robot positions, metres (..., 2).
        points: obstacle points in the same (world) frame, metres (M, 2).
        eta: repulsive gain.
        rho0: influence distance, metres; points farther away exert nothing.
        weights: (M,) per-point weights (default 1).
        goal: goal position (2,) for the goal factors.
        goal_factor: ``"off"``, ``"exp"`` or ``"ge_cui"`` (see the module doc).

    Returns:
        (..., 2) forces.
    """
    qq = np.asarray(q, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out_shape = qq.shape
    qf = qq.reshape(-1, 2)
    if pts.shape[0] == 0 or eta == 0.0:
        return np.zeros(out_shape, dtype=np.float64)
    w = np.ones(pts.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    diff = qf[:, None, :] - pts[None, :, :]  # (Q, M, 2) obstacle -> robot
    rho = np.maximum(np.hypot(diff[..., 0], diff[..., 1]), MIN_RHO)
    inside = rho <= rho0
    inv = np.where(inside, 1.0 / rho - 1.0 / rho0, 0.0)
    mag = eta * inv / rho**2 * w[None, :]
    unit = diff / rho[..., None]
    f1 = np.sum(mag[..., None] * unit, axis=1)  # (Q, 2)
    if goal is None or goal_factor == "off":
        return f1.reshape(out_shape)
    g = np.asarray(goal, dtype=np.float64)
    to_goal = g[None, :] - qf
    rho_g = np.hypot(to_goal[:, 0], to_goal[:, 1])
    if goal_factor == "exp":
        factor = 1.0 - np.exp(-alpha_goal * rho_g**2)
        return (f1 * factor[:, None]).reshape(out_shape)
    if goal_factor == "ge_cui":
        n = ge_cui_n
        f_rep1 = f1 * (rho_g**n)[:, None]
        u_g = to_goal / np.maximum(rho_g, 1e-12)[:, None]
        # At the goal the direction is undefined and F2 is taken as 0 (rho_g^(n-1) would
        # divide by zero for n < 1).
        at_goal = rho_g <= 0.0
        g_pow = np.where(at_goal, 0.0, np.maximum(rho_g, 1e-300) ** (n - 1.0))
        f2_mag = 0.5 * n * eta * np.sum(inv**2 * w[None, :], axis=1) * g_pow
        return (f_rep1 + f2_mag[:, None] * u_g).reshape(out_shape)
    raise ValueError(f"goal_factor must be 'off', 'exp' or 'ge_cui', got {goal_factor!r}")


def clip_norm(f: ArrayLike, max_norm: float) -> NDArray[np.float64]:
    """Scale vectors (..., 2) down so that no norm exceeds ``max_norm``."""
    v = np.asarray(f, dtype=np.float64)
    n = np.hypot(v[..., 0], v[..., 1])[..., None]
    return np.asarray(np.where(n > max_norm, v * (max_norm / np.maximum(n, 1e-12)), v))


def beam_weights(angle_increment: float, count: int) -> NDArray[np.float64]:
    """Each beam's share of the full circle, so summed forces do not scale with beam count:
    a (count,) array shared between calls with the same arguments (do not modify it; it is
    left writable so the compiled kernels see one array type)."""
    key = (float(angle_increment), int(count))
    w = _WEIGHTS.get(key)
    if w is None:
        w = np.full(count, abs(angle_increment) / (2.0 * math.pi))
        if len(_WEIGHTS) >= 64:
            _WEIGHTS.clear()
        _WEIGHTS[key] = w
    return w


#: beam_weights' arrays by (increment, count): the controller asks for the same one each step
_WEIGHTS: dict[tuple[float, int], NDArray[np.float64]] = {}


@nb.njit(cache=True)
def _repulsion_sums(
    qx: float, qy: float, pts: NDArray[np.float64], w: NDArray[np.float64], rho0: float
) -> tuple[float, float, float]:
    fx = 0.0
    fy = 0.0
    s2 = 0.0
    for i in range(pts.shape[0]):
        ddx = qx - pts[i, 0]
        ddy = qy - pts[i, 1]
        rho = max(math.sqrt(ddx * ddx + ddy * ddy), MIN_RHO)
        if rho > rho0:
            continue
        inv = 1.0 / rho - 1.0 / rho0
        mag = inv / (rho * rho) * w[i]
        fx += mag * ddx / rho
        fy += mag * ddy / rho
        s2 += inv * inv * w[i]
    return fx, fy, s2


def repulsive_force_at(
    q: ArrayLike,
    points: NDArray[np.float64],
    *,
    eta: float,
    rho0: float,
    weights: NDArray[np.float64],
    goal: ArrayLike | None = None,
    goal_factor: GoalFactor = "off",
    alpha_goal: float = 4.0,
    ge_cui_n: float = 2.0,
) -> NDArray[np.float64]:
    """:func:`repulsive_force` at one position (2,), compiled: the controller's hot path."""
    qq = np.asarray(q, dtype=np.float64)
    pts = as_points(points)
    if pts.shape[0] == 0 or eta == 0.0:
        return np.zeros(2)
    fx, fy, s2 = _repulsion_sums(
        float(qq[0]), float(qq[1]), pts, np.ascontiguousarray(weights, dtype=np.float64), rho0
    )
    f1 = np.array([eta * fx, eta * fy])
    if goal is None or goal_factor == "off":
        return f1
    g = np.asarray(goal, dtype=np.float64)
    rho_g = math.hypot(g[0] - qq[0], g[1] - qq[1])
    if goal_factor == "exp":
        return np.asarray(f1 * (1.0 - math.exp(-alpha_goal * rho_g**2)))
    if goal_factor == "ge_cui":
        n = ge_cui_n
        if rho_g <= 0.0:  # at the goal: both terms vanish (see repulsive_force)
            return np.zeros(2)
        u = (g - qq) / max(rho_g, 1e-12)
        return np.asarray(f1 * rho_g**n + 0.5 * n * eta * s2 * rho_g ** (n - 1.0) * u)
    raise ValueError(f"goal_factor must be 'off', 'exp' or 'ge_cui', got {goal_factor!r}")


@dataclass(frozen=True, init=False)
class Forces:
    """Force components at the robot (world frame, (2,) each; (..., 2) for a whole field)."""

    attractive: NDArray[np.float64]
    repulsive: NDArray[np.float64]
    total: NDArray[np.float64]

    def __init__(
        self,
        attractive: NDArray[np.float64],
        repulsive: NDArray[np.float64],
        total: NDArray[np.float64],
    ) -> None:
        # what the frozen dataclass's own __init__ sets, without its object.__setattr__
        # call per field (the controller makes one a step)
        d = self.__dict__
        d["attractive"] = attractive
        d["repulsive"] = repulsive
        d["total"] = total


@dataclass(frozen=True)
class FieldState:
    """The potential field exactly as the controller applied it in one step.

    The controller's effective values (escape boost, adaptive rho0, escape damping) live
    here, so that whoever draws the field (the studio, RViz markers) draws the applied one.

    Attributes:
        goal: (2,) goal position, m (for the goal factor).
        att_gain: attractive gain ``k_att``.
        conic_distance: distance beyond which the attraction stops growing, m (boosted
            during an escape).
        rep_gain: repulsive gain ``eta``.
        rho0: effective influence distance, m (``adaptive_rho0`` may shrink it).
        rep_scale: factor on the repulsion (``escape_rep_scale`` during an escape, else 1).
        goal_factor, alpha_goal, ge_cui_n: the GNRON goal factor (see the module doc).
        max_force: norm clip of the total force.
    """

    goal: NDArray[np.float64]
    att_gain: float
    conic_distance: float
    rep_gain: float
    rho0: float
    rep_scale: float
    goal_factor: GoalFactor
    alpha_goal: float
    ge_cui_n: float
    max_force: float


_GOAL_FACTOR_CODE = {"off": 0, "exp": 1, "ge_cui": 2}


def goal_factor_code(goal_factor: str) -> int:
    """The compiled field's code of a ``goal_factor`` name; ValueError for another name."""
    code = _GOAL_FACTOR_CODE.get(goal_factor)
    if code is None:
        raise ValueError(f"goal_factor must be 'off', 'exp' or 'ge_cui', got {goal_factor!r}")
    return code


@nb.njit(cache=True)
def _field_at(
    qx,
    qy,
    tx,
    ty,
    pts,
    w,
    eta,
    rho0,
    gx,
    gy,
    goal_code,
    alpha_goal,
    ge_cui_n,
    two,
    rep_scale,
    att_gain,
    conic,
    max_force,
    out,
):
    """The scalar path of :func:`field_forces` in one call: fills ``out`` (3, 2) with the
    attraction, the scaled repulsion and the clipped total at (qx, qy). The arithmetic is
    the Python path's, operation for operation: :func:`~planner.control.pymath.py_hypot`
    where it used ``math.hypot``, the C library's ``pow`` (``two`` is 2.0 passed at run time
    so the compiler keeps ``pow(x, 2.0)``, which is not always ``x * x``)."""
    dx = tx - qx
    dy = ty - qy
    dist = py_hypot(dx, dy)
    k = att_gain * (conic / dist if dist > conic else 1.0)
    ax = k * dx
    ay = k * dy
    rx = 0.0
    ry = 0.0
    if pts.shape[0] != 0 and eta != 0.0:
        fx, fy, s2 = _repulsion_sums(qx, qy, pts, w, rho0)
        rx = eta * fx
        ry = eta * fy
        if goal_code == 1:
            rho_g = py_hypot(gx - qx, gy - qy)
            f = 1.0 - math.exp(-alpha_goal * rho_g**two)
            rx = rx * f
            ry = ry * f
        elif goal_code == 2:
            rho_g = py_hypot(gx - qx, gy - qy)
            if rho_g <= 0.0:
                rx = 0.0
                ry = 0.0
            else:
                n = ge_cui_n
                m = max(rho_g, 1e-12)
                ux = (gx - qx) / m
                uy = (gy - qy) / m
                b = 0.5 * n * eta * s2 * rho_g ** (n - 1.0)
                pn = rho_g**n
                rx = rx * pn + b * ux
                ry = ry * pn + b * uy
    rx = rx * rep_scale
    ry = ry * rep_scale
    out[0, 0] = ax
    out[0, 1] = ay
    out[1, 0] = rx
    out[1, 1] = ry
    tx_ = ax + rx
    ty_ = ay + ry
    n_tot = py_hypot(tx_, ty_)
    if n_tot > max_force:
        c = max_force / n_tot
        tx_ = tx_ * c
        ty_ = ty_ * c
    out[2, 0] = tx_
    out[2, 1] = ty_


def field_forces(
    xy: ArrayLike,
    target: ArrayLike,
    obstacles: NDArray[np.float64],
    weights: NDArray[np.float64],
    field: FieldState,
) -> Forces:
    """Attraction to ``target`` (2,), repulsion from ``obstacles`` (M, 2) with per-point
    ``weights`` (M,), and their clipped sum, at ``xy``: one position (2,) (compiled scalar
    path, the controller's own) or many (..., 2) (vectorised, for drawing a field). Metres in,
    forces in the units of the gains out."""
    q = np.asarray(xy, dtype=np.float64)
    rep_args: dict[str, Any] = {
        "eta": field.rep_gain,
        "rho0": field.rho0,
        "weights": weights,
        "goal": field.goal,
        "goal_factor": field.goal_factor,
        "alpha_goal": field.alpha_goal,
        "ge_cui_n": field.ge_cui_n,
    }
    if q.shape == (2,):
        code = goal_factor_code(field.goal_factor)
        t = np.asarray(target, dtype=np.float64)
        g = field.goal
        if g is None:
            code, gx, gy = 0, 0.0, 0.0
        else:
            gx, gy = float(g[0]), float(g[1])
        out = np.empty((3, 2))
        _field_at(
            float(q[0]),
            float(q[1]),
            float(t[0]),
            float(t[1]),
            as_points(obstacles),
            np.ascontiguousarray(weights, dtype=np.float64),
            float(field.rep_gain),
            float(field.rho0),
            gx,
            gy,
            code,
            float(field.alpha_goal),
            float(field.ge_cui_n),
            2.0,
            float(field.rep_scale),
            float(field.att_gain),
            float(field.conic_distance),
            float(field.max_force),
            out,
        )
        return Forces(out[0], out[1], out[2])
    att = attractive_force(q, target, k_att=field.att_gain, conic_distance=field.conic_distance)
    rep = np.asarray(repulsive_force(q, obstacles, **rep_args) * field.rep_scale)
    return Forces(att, rep, clip_norm(att + rep, field.max_force))
