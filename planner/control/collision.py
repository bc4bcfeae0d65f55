"""Collision prediction: forward-simulate a command and slow down or stop before a contact.

Before a command is sent, :class:`CollisionPredictor` rolls the unicycle forward from the
measured twist towards the command under the robot's acceleration limits, for a horizon
``max_allowed_time_to_collision_up_to_carrot`` (RPP's name; about 1-2 s) in steps of
``simulation_time_step``, and checks the footprint at each step against

* the latest laser points (world frame), held where they are,
* the known map's lethal cells (its distance field; none in mapless mode),
* moving obstacles at their predicted positions ``p + v t`` (discs, from the tracker).

A *contact* is a footprint clearance below ``collision_margin``; a robot already closer than
that only counts as colliding when it would get closer still (so it can drive out of a tight
spot). The behaviours follow Nav2's collision monitor:

* **approach**: when the command is predicted to touch within the horizon, the forward speed
  is scaled by the largest factor in [0, 1] (bisection, 1/64 resolution) whose own rollout
  (the robot braking or slowing from its present speed) stays clear: the braking distance is
  part of the check;
* **stop**: when even braking at once is predicted to touch, ``v = 0`` (the turn is kept, so
  the APF and the replanning can find a way around);
* **evade**: when braking is predicted to touch *and* a moving obstacle is involved (it is
  coming at the robot), a few escape twists (full, half and reverse speed, each straight and
  turning either way) are rolled out and the one with the latest contact (none best) is sent:
  a velocity-obstacle style choice, so a stopped robot steps out of a crossing obstacle's
  way rather than waiting to be hit;
* **slowdown**: when the rollout comes within ``slowdown_margin`` but not within the
  collision margin, the speed is multiplied by ``slowdown_ratio``.

The rollout and the clearance tests are compiled (numba); a polygon footprint (robot frame,
(P, 2)) is used when given, else the circle of ``radius``.

Example::

    pred = CollisionPredictor(PredictionOptions(horizon=1.5))
    wall = np.array([[0.7, y] for y in np.linspace(-1, 1, 41)])
    out = pred.check(Pose2D(0, 0, 0), Twist2D(0.5, 0), Twist2D(0.5, 0), wall, radius=0.1,
                     acc=(2.5, 2.5, 3.2))
    assert out.behaviour == "approach" and out.scale < 1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.control.path_tracker import _point_at, _project_progress
from planner.kernels import njit
from planner.types import Pose2D, Twist2D, as_points
from planner.world.geometry import nearest_lethal_square

_EMPTY_1 = np.zeros(0)
_EMPTY_2 = np.zeros((0, 2))
_EMPTY_5 = np.zeros((0, 5))
_EMPTY_GRID = np.zeros((0, 0))


@dataclass(frozen=True)
class PredictionOptions:
    """Collision prediction parameters (``apf_local``; s, m)."""

    enabled: bool = True
    horizon: float = 1.5
    time_step: float = 0.1
    collision_margin: float = 0.03
    slowdown_margin: float = 0.15
    slowdown_ratio: float = 0.6
    #: roll out along the followed path (:class:`PathFollow`) instead of holding the twist
    follow_path: bool = False


@dataclass(frozen=True)
class PathFollow:
    """The path the controller follows, for a rollout that follows it too.

    Attributes:
        path: (L, 2) the path, m.
        s: (L,) arc length at each vertex, m.
        progress: the robot's arc length along it, m.
        lookahead: the controller's lookahead distance, m.
        kp: heading gain of the turn rate, 1/s (the controller's heading PID's ``kp``).
        rotate_angle: heading error above which the robot turns in place, rad.
        w_max: turn-rate limit, rad/s.
    """

    path: NDArray[np.float64]
    s: NDArray[np.float64]
    progress: float
    lookahead: float
    kp: float
    rotate_angle: float
    w_max: float


@dataclass(frozen=True, init=False)
class Prediction:
    """What the predictor decided for one command.

    Attributes:
        twist: the command to send (m/s, rad/s).
        scale: the factor applied to the forward speed.
        behaviour: ``"free"``, ``"slowdown"``, ``"approach"``, ``"stop"``, ``"evade"`` or
            ``"off"``.
        time_to_collision: s, of the original command (inf: none within the horizon).
        trail: (N, 3) predicted poses ``x, y, theta`` of the sent command (m, rad).
    """

    twist: Twist2D
    scale: float
    behaviour: str
    time_to_collision: float
    trail: NDArray[np.float64]

    def __init__(
        self,
        twist: Twist2D,
        scale: float,
        behaviour: str,
        time_to_collision: float,
        trail: NDArray[np.float64],
    ) -> None:
        # the frozen dataclass's fields, set without object.__setattr__ (one a step;
        # tests/planner/test_frozen_of.py checks this matches the fields)
        d = self.__dict__
        d["twist"] = twist
        d["scale"] = scale
        d["behaviour"] = behaviour
        d["time_to_collision"] = time_to_collision
        d["trail"] = trail


@njit(cache=True)
def _point_clearance(px, py, x, y, c, s, radius, poly):
    """Clearance (m) from the footprint at (x, y, heading cos c / sin s) to a point;
    negative inside. Polygon (P, 2) in the robot frame when P >= 3, else the circle."""
    dx = px - x
    dy = py - y
    n = poly.shape[0]
    if n < 3:
        return math.sqrt(dx * dx + dy * dy) - radius
    # the point in the robot frame
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    best = 1e300
    inside = False
    j = n - 1
    for i in range(n):
        ax = poly[j, 0]
        ay = poly[j, 1]
        bx = poly[i, 0]
        by = poly[i, 1]
        ex = bx - ax
        ey = by - ay
        ll = ex * ex + ey * ey
        t = 0.0 if ll <= 0.0 else ((lx - ax) * ex + (ly - ay) * ey) / ll
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        qx = ax + t * ex - lx
        qy = ay + t * ey - ly
        d = qx * qx + qy * qy
        if d < best:
            best = d
        if (ay > ly) != (by > ly):
            xc = ax + (ly - ay) * (bx - ax) / (by - ay)
            if lx < xc:
                inside = not inside
        j = i
    d = math.sqrt(best)
    return -d if inside else d


#: below this lower bound of the map clearance (m) the exact distance is computed
_EXACT_BELOW = 0.3


@njit(cache=True)
def _cells_distance(dist, fx, fy, r):
    """Exact distance (cells) from the continuous grid point (fx, fy) to the nearest lethal
    cell (``dist <= 0``) taken as a square, within ``r`` cells (a large value if none)."""
    return nearest_lethal_square(dist, fx, fy, r, True, 1e300)


@njit(cache=True)
def _clearance_at(x, y, th, pts, idx, n_idx, radius, poly, circ, dist, ox, oy, res, movers, t):
    c = math.cos(th)
    s = math.sin(th)
    best = 1e300
    for k in range(n_idx):
        i = idx[k]
        d = _point_clearance(pts[i, 0], pts[i, 1], x, y, c, s, radius, poly)
        if d < best:
            best = d
    for k in range(movers.shape[0]):
        mx = movers[k, 0] + movers[k, 2] * t
        my = movers[k, 1] + movers[k, 3] * t
        d = _point_clearance(mx, my, x, y, c, s, radius, poly) - movers[k, 4]
        if d < best:
            best = d
    if dist.shape[0] > 0:
        fx = (x - ox) / res
        fy = (y - oy) / res
        ix = int(math.floor(fx))
        iy = int(math.floor(fy))
        if 0 <= ix < dist.shape[1] and 0 <= iy < dist.shape[0]:
            # a lower bound: the nearest lethal cell as a square, the robot anywhere in its
            # own cell; near enough to matter, the exact distance to the lethal squares
            dc = dist[iy, ix]
            d = dc - 1.2072 * res - circ
            if d < _EXACT_BELOW:
                d = _cells_distance(dist, fx, fy, int(dc / res) + 2) * res - circ
        else:
            d = -1.0
        if d < best:
            best = d
    return best


@njit(cache=True)
def _rollout(
    x,
    y,
    th,
    v,
    w,
    v_cmd,
    w_cmd,
    acc,
    dec,
    accw,
    step,
    n_steps,
    pts,
    idx,
    n_idx,
    radius,
    poly,
    circ,
    dist,
    ox,
    oy,
    res,
    movers,
    stop_margin,
    slow_margin,
    trail,
    path,
    path_s,
    progress,
    lookahead,
    kp,
    rotate_angle,
    wmax,
):
    """Roll the unicycle forward; returns (t_contact, t_slow) (inf when none) and fills
    ``trail`` (n_steps + 1, 3).

    With a ``path`` (L >= 2 points, arc lengths ``path_s``) the twist ``(v_cmd, w_cmd)`` is
    the target of the first step only; from the second on the rollout follows the path as
    the controller does: the target turn rate ``kp e`` (clipped to ``wmax``) towards the
    point ``lookahead`` metres past the
    rolled-out pose's own progress, and the speed ``v_cmd cos e`` (0 when ``|e|`` exceeds
    ``rotate_angle``: it turns in place). With fewer points the twist is held."""
    c0 = _clearance_at(
        x, y, th, pts, idx, n_idx, radius, poly, circ, dist, ox, oy, res, movers, 0.0
    )
    stop_th = min(stop_margin, c0 - 0.005)
    slow_th = min(slow_margin, c0 - 0.005)
    t_stop = math.inf
    t_slow = math.inf
    trail[0, 0] = x
    trail[0, 1] = y
    trail[0, 2] = th
    follow = path.shape[0] >= 2
    w_lim = max(wmax, 1e-9)
    vt = v_cmd
    wt = w_cmd
    s_prog = progress
    for k in range(1, n_steps + 1):
        if follow and k > 1:
            s_prog = _project_progress(path, path_s, s_prog, 2.0 * lookahead + v_cmd * step, x, y)
            tx, ty = _point_at(path, path_s, s_prog + lookahead)
            ddx = tx - x
            ddy = ty - y
            if ddx * ddx + ddy * ddy < 1e-6:
                wt = 0.0
                vt = 0.0
            else:
                e = math.atan2(ddy, ddx) - th
                e = math.atan2(math.sin(e), math.cos(e))
                wt = kp * e
                wt = -w_lim if wt < -w_lim else w_lim if wt > w_lim else wt
                vt = 0.0 if abs(e) > rotate_angle or v_cmd <= 0.0 else v_cmd * math.cos(e)
        dv = vt - v
        lo = -dec * step
        hi = acc * step
        v += lo if dv < lo else hi if dv > hi else dv
        dw = wt - w
        lw = accw * step
        w += -lw if dw < -lw else lw if dw > lw else dw
        mid = th + 0.5 * w * step
        x += v * step * math.cos(mid)
        y += v * step * math.sin(mid)
        th += w * step
        trail[k, 0] = x
        trail[k, 1] = y
        trail[k, 2] = th
        t = k * step
        cl = _clearance_at(
            x, y, th, pts, idx, n_idx, radius, poly, circ, dist, ox, oy, res, movers, t
        )
        if cl < slow_th and t_slow == math.inf:
            t_slow = t
        if cl < stop_th:
            t_stop = t
            for j in range(k + 1, n_steps + 1):
                trail[j, 0] = x
                trail[j, 1] = y
                trail[j, 2] = th
            break
    return t_stop, t_slow


@njit(cache=True)
def _near(pts, x, y, reach):
    idx = np.empty(pts.shape[0], dtype=np.int64)
    n = 0
    r2 = reach * reach
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        if dx * dx + dy * dy <= r2:
            idx[n] = i
            n += 1
    return idx, n


#: :func:`_predict`'s behaviour codes, and their names in :class:`Prediction`
_FREE, _SLOWDOWN, _STOP, _EVADE, _APPROACH = 0, 1, 2, 3, 4
_BEHAVIOURS = ("free", "slowdown", "stop", "evade", "approach")


@njit(cache=True)
def _predict(
    x,
    y,
    th,
    v,
    w,
    cmd_v,
    cmd_w,
    acc,
    dec,
    accw,
    step,
    n_steps,
    horizon,
    pts,
    radius,
    poly,
    circ,
    dist,
    ox,
    oy,
    res,
    movers,
    stop_margin,
    slow_margin,
    slow_ratio,
    v_min,
    v_max,
    w_max,
    trail,
    scratch,
    best,
    path,
    path_s,
    progress,
    lookahead,
    kp,
    rotate_angle,
    w_follow,
    no_path,
    no_s,
):
    """The whole decision of :meth:`CollisionPredictor.check` in one call (the module doc's
    behaviours, in that order): returns ``(code, v, w, scale, t_contact)`` (a code of
    :data:`_BEHAVIOURS`; m/s, rad/s, -, s) and fills ``trail`` (n_steps + 1, 3) with the
    sent command's rollout. ``scratch`` and ``best`` are work trails of the same shape;
    ``no_path`` / ``no_s`` empty (0, 2) / (0,) arrays for the held escape rollouts."""
    vmax = max(abs(v), abs(cmd_v), abs(v_min), abs(v_max))
    reach = vmax * horizon + radius + slow_margin + 0.05
    idx, n_idx = _near(pts, x, y, reach)
    args = (acc, dec, accw, step, n_steps, pts, idx, n_idx, radius, poly, circ, dist, ox, oy)
    t_stop, t_slow = _rollout(
        x, y, th, v, w, cmd_v, cmd_w, *args, res, movers, stop_margin, slow_margin, trail,
        path, path_s, progress, lookahead, kp, rotate_angle, w_follow,
    )  # fmt: skip
    if t_stop == math.inf:
        if t_slow == math.inf or cmd_v <= 0.0:
            return _FREE, cmd_v, cmd_w, 1.0, math.inf
        _rollout(
            x, y, th, v, w, cmd_v * slow_ratio, cmd_w, *args, res, movers, stop_margin,
            slow_margin, trail, path, path_s, progress, lookahead, kp, rotate_angle, w_follow,
        )  # fmt: skip
        return _SLOWDOWN, cmd_v * slow_ratio, cmd_w, slow_ratio, math.inf
    if cmd_v <= 0.0:
        # reversing or turning in place into something: stop the translation
        _rollout(
            x, y, th, v, w, 0.0, cmd_w, *args, res, movers, stop_margin, slow_margin, trail,
            path, path_s, progress, lookahead, kp, rotate_angle, w_follow,
        )  # fmt: skip
        return _STOP, 0.0, cmd_w, 0.0, t_stop
    ts0, _ = _rollout(
        x, y, th, v, w, 0.0, cmd_w, *args, res, movers, stop_margin, slow_margin, scratch,
        path, path_s, progress, lookahead, kp, rotate_angle, w_follow,
    )  # fmt: skip
    if ts0 != math.inf:
        trail[:] = scratch
        if movers.shape[0] and (v_max > 0 or v_min < 0):
            best_t = ts0
            best_v = 0.0
            best_w = cmd_w
            for vc in (v_max, 0.5 * v_max, v_min):
                for wc in (cmd_w, 0.0, 0.5 * w_max, -0.5 * w_max):
                    tc, _ = _rollout(
                        x, y, th, v, w, vc, wc, *args, res, movers, stop_margin, slow_margin,
                        scratch, no_path, no_s, progress, lookahead, kp, rotate_angle, w_follow,
                    )  # fmt: skip
                    if tc > best_t + 1e-9:
                        best_t = tc
                        best_v = vc
                        best_w = wc
                        trail[:] = scratch
            if best_v != 0.0:
                return _EVADE, best_v, best_w, 1.0, t_stop
        return _STOP, 0.0, cmd_w, 0.0, t_stop
    lo = 0.0  # clear
    hi = 1.0  # touches
    best[:] = scratch
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        ts, _ = _rollout(
            x, y, th, v, w, cmd_v * mid, cmd_w, *args, res, movers, stop_margin, slow_margin,
            scratch, path, path_s, progress, lookahead, kp, rotate_angle, w_follow,
        )  # fmt: skip
        if ts == math.inf:
            lo = mid
            best[:] = scratch
        else:
            hi = mid
    trail[:] = best
    return _APPROACH, cmd_v * lo, cmd_w, lo, t_stop


def footprint_clearance(
    pose: Pose2D,
    points: NDArray[np.float64],
    *,
    radius: float,
    polygon: NDArray[np.float64] | None = None,
) -> float:
    """Distance (m) from the footprint at ``pose`` to the nearest of ``points`` (M, 2)
    (inf when there are none; negative inside the footprint)."""
    if points.shape[0] == 0:
        return math.inf
    poly = _EMPTY_2 if polygon is None else np.ascontiguousarray(polygon, dtype=np.float64)
    pts = np.ascontiguousarray(points, dtype=np.float64)
    return float(_points_clearance(pose.x, pose.y, pose.theta, pts, radius, poly))


@njit(cache=True)
def _points_clearance(x, y, th, pts, radius, poly):
    """:func:`_clearance_at` over every point of ``pts`` with no movers and no map (the same
    loop, without an index array)."""
    c = math.cos(th)
    s = math.sin(th)
    best = 1e300
    for i in range(pts.shape[0]):
        d = _point_clearance(pts[i, 0], pts[i, 1], x, y, c, s, radius, poly)
        if d < best:
            best = d
    return best


class CollisionPredictor:
    """Checks commands by rolling them out (see the module doc)."""

    def __init__(self, options: PredictionOptions) -> None:
        self.options = options
        # the kernel's scratch trails (its braking and bisection rollouts), reused
        self._scratch = np.empty((0, 3))
        self._best = np.empty((0, 3))
        #: the last distance field given and its float64 C-contiguous form
        self._dist_in: NDArray[np.float64] | None = None
        self._dist = _EMPTY_GRID
        #: (options, n_steps and the options' floats) for the options last used
        self._consts: tuple[PredictionOptions | None, int, float, float, float, float, float] = (
            None, 1, 0.0, 0.0, 0.0, 0.0, 0.0
        )  # fmt: skip

    def check(
        self,
        pose: Pose2D,
        twist: Twist2D,
        cmd: Twist2D,
        points: NDArray[np.float64],
        *,
        radius: float,
        acc: tuple[float, float, float],
        polygon: NDArray[np.float64] | None = None,
        inscribed: float | None = None,
        movers: NDArray[np.float64] | None = None,
        distance: NDArray[np.float64] | None = None,
        origin: tuple[float, float] = (0.0, 0.0),
        resolution: float = 1.0,
        v_range: tuple[float, float] = (0.0, 0.0),
        w_max: float = 0.0,
        follow: PathFollow | None = None,
    ) -> Prediction:
        """The command to send instead of ``cmd``.

        Args:
            pose, twist: the robot's pose and measured twist (m, rad, m/s, rad/s).
            cmd: the controller's command.
            points: (M, 2) laser points in the world, m.
            radius: the footprint's circumscribed radius (the circle when no polygon), m.
            acc: ``(acc_lim_x, decel_lim_x, acc_lim_theta)``, m/s^2 and rad/s^2.
            polygon: (P, 2) footprint polygon in the robot frame, m (None: the circle).
            inscribed: the polygon's inscribed radius, m: the disc checked against the map's
                distance field (the laser points get the exact polygon; the map check is
                a cheap one for what the laser does not see). None: ``radius``.
            movers: (K, 5) moving discs ``x, y, vx, vy, r`` (m, m/s), predicted ``p + v t``.
            distance: (H, W) distance (m) from each cell centre to the nearest lethal cell
                of the known map (None: no map); with ``origin`` (m) and ``resolution`` (m).
            v_range, w_max: the robot's speed range (m/s) and turn-rate limit (rad/s), for
                the escape twists of the evade behaviour (zeros: no evading).
            follow: the followed path; with ``follow_path`` the command's own rollout (and
                its slower and braking variants) follows it after the first step, as the
                controller will, instead of holding the command's turn rate for the whole
                horizon (a held turn in clutter sweeps into the obstacles the path passes
                between). The evade behaviour's escape twists are held.
        """
        o = self.options
        if not o.enabled:
            trail = np.empty((self.constants()[0] + 1, 3))
            trail[:] = (pose.x, pose.y, pose.theta)
            return Prediction(cmd, 1.0, "off", math.inf, trail)
        if o.follow_path and follow is not None and follow.path.shape[0] >= 2:
            fp = follow
            f_path = np.ascontiguousarray(fp.path, dtype=np.float64)
            f_s = np.ascontiguousarray(fp.s, dtype=np.float64)
            f_args = (fp.progress, fp.lookahead, fp.kp, fp.rotate_angle, fp.w_max)
        else:
            f_path, f_s, f_args = _EMPTY_2, _EMPTY_1, (0.0, 0.0, 0.0, 0.0, 0.0)
        (step, n_steps, horizon, pts, radius_, poly, circ, dist, ox, oy, res, mv, stop_margin,
         slow_margin, slow_ratio, v_min, v_max, w_lim, scratch, best) = self.step_inputs(
            points, radius=radius, acc=acc, polygon=polygon, inscribed=inscribed, movers=movers,
            distance=distance, origin=origin, resolution=resolution, v_range=v_range,
            w_max=w_max,
        )  # fmt: skip
        trail = np.empty((n_steps + 1, 3))
        code, v_out, w_out, scale, t_stop = _predict(
            float(pose.x), float(pose.y), float(pose.theta), float(twist.v), float(twist.w),
            float(cmd.v), float(cmd.w), float(acc[0]), float(acc[1]), float(acc[2]), step,
            n_steps, horizon, pts, radius_, poly, circ, dist, ox, oy, res, mv, stop_margin,
            slow_margin, slow_ratio, v_min, v_max, w_lim, trail, scratch, best, f_path, f_s,
            *f_args, _EMPTY_2, _EMPTY_1,
        )  # fmt: skip
        return self.take_result(code, v_out, w_out, scale, t_stop, cmd, trail)

    def constants(self) -> tuple[int, float, float, float, float, float]:
        """``n_steps`` and the options' floats, for the options last used."""
        o = self.options
        if self._consts[0] is not o:
            n = max(1, int(math.ceil(o.horizon / o.time_step)))
            self._consts = (o, n, float(o.time_step), float(o.horizon), float(o.collision_margin),
                            float(o.slowdown_margin), float(o.slowdown_ratio))  # fmt: skip
        return self._consts[1:]

    def step_inputs(
        self,
        points: NDArray[np.float64],
        *,
        radius: float,
        acc: tuple[float, float, float],
        polygon: NDArray[np.float64] | None = None,
        inscribed: float | None = None,
        movers: NDArray[np.float64] | None = None,
        distance: NDArray[np.float64] | None = None,
        origin: tuple[float, float] = (0.0, 0.0),
        resolution: float = 1.0,
        v_range: tuple[float, float] = (0.0, 0.0),
        w_max: float = 0.0,
    ) -> tuple[Any, ...]:
        """The arguments of the compiled decision from ``step`` to ``best`` (:meth:`check`'s
        arguments of the same names; the pose, twist, command, trail and path are the
        step's). The predictor must be on."""
        n_steps, time_step, horizon, stop_margin, slow_margin, slow_ratio = self.constants()
        pts, poly, mv, dist, scratch, best = self.step_arrays(
            points, polygon=polygon, movers=movers, distance=distance
        )
        map_radius = radius if inscribed is None or polygon is None else inscribed
        return (
            time_step, n_steps, horizon, pts, float(radius), poly, float(map_radius), dist,
            float(origin[0]), float(origin[1]), float(resolution), mv, stop_margin, slow_margin,
            slow_ratio, float(v_range[0]), float(v_range[1]), float(w_max), scratch, best,
        )  # fmt: skip

    def step_arrays(
        self,
        points: NDArray[np.float64],
        *,
        polygon: NDArray[np.float64] | None,
        movers: NDArray[np.float64] | None,
        distance: NDArray[np.float64] | None,
    ) -> tuple[NDArray[np.float64], ...]:
        """The compiled decision's arrays ``(pts, poly, movers, dist, scratch, best)`` for
        :meth:`check`'s arguments of the same names (the scratch trails reused), for
        :meth:`check` and the local navigator's one-call step
        (:func:`~planner.navigation.local_step.local_step`)."""
        n_steps = self.constants()[0]
        pts = as_points(points)
        poly = _EMPTY_2 if polygon is None else np.ascontiguousarray(polygon, dtype=np.float64)
        mv = _EMPTY_5 if movers is None else np.ascontiguousarray(movers, dtype=np.float64)
        if distance is None:
            dist = _EMPTY_GRID
        elif distance is self._dist_in:
            dist = self._dist  # the map's field again (the same object each step)
        else:
            dist = np.ascontiguousarray(distance, dtype=np.float64)
            if dist is distance or dist.base is distance:  # not a copy: kept for the next step
                self._dist_in, self._dist = distance, dist
        if self._scratch.shape[0] != n_steps + 1:
            self._scratch = np.empty((n_steps + 1, 3))
            self._best = np.empty((n_steps + 1, 3))
        return pts, poly, mv, dist, self._scratch, self._best

    @staticmethod
    def take_result(
        code: int,
        v: float,
        w: float,
        scale: float,
        t_contact: float,
        cmd: Twist2D,
        trail: NDArray[np.float64],
    ) -> Prediction:
        """The :class:`Prediction` of the compiled decision's ``(code, v, w, scale,
        t_contact)`` on the command ``cmd``, with the sent command's rollout ``trail``."""
        if code == _FREE:
            return Prediction(cmd, 1.0, "free", math.inf, trail)
        return Prediction(
            Twist2D(float(v), float(w)),
            float(scale),
            _BEHAVIOURS[code],
            float(t_contact),
            trail,
        )
