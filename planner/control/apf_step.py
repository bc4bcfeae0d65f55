"""The controller's per-step geometry in one compiled call (its hot path).

:meth:`ApfController.compute_velocity_commands <planner.control.controller.ApfController>`
needs, each step while it follows a path: the new progress along the path and the lookahead
point (with ``visible_lookahead``, the line-of-sight carrot), the effective ``rho0``
(``adaptive_rho0``), the forces at the robot and the footprint's distance to the nearest
laser point (for the proximity regulation). :func:`guard_geometry` computes all of them in
one kernel, with the arithmetic of the separate Python steps it replaces
(:meth:`~planner.control.path_tracker.PathTracker.update`, ``point_at``, ``visible_s``,
``effective_rho0``, :func:`~planner.control.apf.field_forces`,
:func:`~planner.control.collision.footprint_clearance`), operation for operation: CPython's
``math.hypot`` as :func:`~planner.control.pymath.py_hypot`, ``bisect_right`` as
``searchsorted(side="right")``. ``tests/planner/test_apf_step.py`` checks it against those
steps bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from planner.control.apf import _field_at
from planner.control.collision import _points_clearance
from planner.control.path_tracker import _point_at, _project_progress, _visible_s
from planner.control.pymath import py_hypot
from planner.kernels import njit

#: the arc-length step (m) of the line-of-sight search (``PathTracker.visible_s``'s default)
VISIBLE_STEP = 0.05


@njit(cache=True)
def guard_geometry(
    x,
    y,
    th,
    path,
    path_s,
    progress,
    length,
    dist,
    window,
    visible,
    visible_radius,
    pts,
    sight,
    weights,
    near_min,
    rho0,
    rho0_floor,
    eta,
    gx,
    gy,
    goal_code,
    alpha_goal,
    ge_cui_n,
    rep_scale,
    att_gain,
    conic,
    max_force,
    two,
    body_radius,
    poly,
    proximity,
    out,
):
    """One step's geometry of the path-following controller.

    Args:
        x, y, th: the robot's pose (m, m, rad).
        path, path_s: (L, 2) the followed path (m) and (L,) its arc length at each vertex.
        progress, length: the progress along it so far and its length (m).
        dist: the lookahead distance (m; boosted during an escape); ``window`` the
            projection window ahead of the progress (m).
        visible, visible_radius: ``visible_lookahead``, and the body radius plus
            ``collision_margin`` (m) the line of sight keeps from the points.
        pts, weights: (M, 2) obstacle points (m) and (M,) their weights.
        sight: (S, 2) the points the line of sight keeps clear of (m; the navigator passes
            the laser hits, without the movers' predicted rims that ``pts`` also holds).
        near_min: (N,) the smallest planned clearance around each path vertex (m; empty:
            ``adaptive_rho0`` off); ``rho0_floor`` the inscribed radius plus 2 cm (m).
        rho0, eta, gx, gy, goal_code, alpha_goal, ge_cui_n, rep_scale, att_gain, conic,
            max_force: the field (see :class:`~planner.control.apf.FieldState`); ``two``
            is 2.0, passed at run time (see :func:`~planner.control.apf._field_at`).
        body_radius, poly: the body's radius (m) and (P, 2) polygon (P < 3: the disc).
        proximity: compute the nearest-point clearance (else inf).
        out: (3, 2) filled with the attraction, repulsion and clipped total force.

    Returns:
        ``(progress, carrot_distance, tx, ty, rho0, nearest)``: the new progress (m), how
        far along the path the target is (m), the target (m), the effective rho0 (m) and
        the footprint's clearance to the nearest point (m; inf: none or not asked).
    """
    s = _project_progress(path, path_s, progress, window, x, y)
    fx, fy = _point_at(path, path_s, s + dist)
    carrot = dist
    tx = fx
    ty = fy
    if visible and sight.shape[0]:
        s1 = min(length, s + dist)
        if s1 - s <= VISIBLE_STEP:
            sv = s1
        else:
            sv = _visible_s(path, path_s, s, s1, x, y, sight, visible_radius, VISIBLE_STEP)
        if sv < s + dist - 1e-9:
            carrot = sv - s
            px, py = _point_at(path, path_s, sv)
            dx = px - x
            dy = py - y
            d_vis = py_hypot(dx, dy)
            d_full = py_hypot(fx - x, fy - y)
            if d_vis > 1e-6:
                k = max(d_full, d_vis) / d_vis
                tx = x + k * dx
                ty = y + k * dy
    r0 = rho0
    if near_min.shape[0]:
        i = np.searchsorted(path_s, s, side="right") - 1
        i = min(max(i, 0), near_min.shape[0] - 1)
        r0 = min(rho0, max(near_min[i], rho0_floor))
    _field_at(
        x, y, tx, ty, pts, weights, eta, r0, gx, gy, goal_code, alpha_goal, ge_cui_n, two,
        rep_scale, att_gain, conic, max_force, out,
    )  # fmt: skip
    nearest = math.inf
    if proximity and pts.shape[0]:
        nearest = _points_clearance(x, y, th, pts, body_radius, poly)
    return s, carrot, tx, ty, r0, nearest
