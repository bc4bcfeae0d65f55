"""The reference cell walk of the simulated laser: exact grid traversal of each ray.

Rays are cast through the occupancy grid with an exact cell traversal (Amanatides & Woo,
"A Fast Voxel Traversal Algorithm for Ray Tracing", 1987; :func:`cast_rays`), optionally
jumping through open space by each cell's free radius (:func:`skip_field`, sphere tracing
with a cell-exact final step), and against discs analytically
(:func:`ray_disc_intersections`). :class:`planner.sim.ray_caster.RayCaster` is the fast
path the simulators use; it is tested against this walk.

Units: cells inside the kernels, metres and radians at the public functions; grids are
``occupied[iy, ix]`` with row 0 at the map origin.

Example::

    occ = np.zeros((20, 20), dtype=bool)
    occ[:, 12] = True
    r = cast_rays(occ, GridGeometry(20, 20, 0.1), (0.55, 1.05), np.array([0.0]), 3.5)
    assert abs(r[0] - 0.65) < 1e-9
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.kernels import njit
from planner.world.edt import distance_to_features
from planner.world.grid import GridGeometry

#: Free radii below this (cells) are not worth a jump: the ray walks cell by cell instead.
_MIN_JUMP = 1.0
#: Safety margin (cells) taken off every free radius: covers the float32 rounding of the
#: field (< 1e-4 cells for maps up to 10^4 cells across) and the float64 error of ray points.
_FIELD_MARGIN = 1e-3


@njit(cache=True)
def _cast_one(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    gx: float,
    gy: float,
    dx: float,
    dy: float,
    rmax: float,
) -> float:
    """Distance (grid units) to the first occupied cell along one ray, or inf.

    ``dist`` is either empty or (H, W) from :func:`skip_field`: each cell's free radius, a
    distance no point of the cell can travel in any direction without reaching an occupied
    cell. With it, the ray jumps through open space by the free radius of the cell it is
    in (sphere tracing), again whenever the exact walk enters a cell with a free radius of
    at least a cell, and walks the last cells exactly; a jump never passes a cell the ray
    touches and never ends inside one, and every reported distance is computed from the
    origin by the exact walk's formula, so the result is identical to the plain walk."""
    h, w = occ.shape
    if not (math.isfinite(dx) and math.isfinite(dy)):
        return math.nan
    # Clip the ray to the map rectangle [0, w] x [0, h] (slab method).
    t0 = 0.0
    t1 = math.inf
    if dx != 0.0:
        ta = (0.0 - gx) / dx
        tb = (w - gx) / dx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif gx < 0.0 or gx >= w:
        return math.inf
    if dy != 0.0:
        ta = (0.0 - gy) / dy
        tb = (h - gy) / dy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif gy < 0.0 or gy >= h:
        return math.inf
    if t0 > t1 or t0 > rmax:
        return math.inf
    use_field = dist.shape[0] == h and dist.shape[1] == w
    sx = 1 if dx > 0.0 else -1
    sy = 1 if dy > 0.0 else -1
    inv_dx = 1.0 / dx if dx != 0.0 else math.inf
    inv_dy = 1.0 / dy if dy != 0.0 else math.inf
    t_entry = t0
    # First cell: the origin's cell, or the cell where the ray enters the map.
    ix = min(max(int(math.floor(gx + t0 * dx)), 0), w - 1)
    iy = min(max(int(math.floor(gy + t0 * dy)), 0), h - 1)
    while True:
        if use_field:
            skip = dist[iy, ix]
            while skip >= _MIN_JUMP:
                t_entry += skip
                if t_entry > rmax or t_entry >= t1:
                    return math.inf
                ix = min(max(int(math.floor(gx + t_entry * dx)), 0), w - 1)
                iy = min(max(int(math.floor(gy + t_entry * dy)), 0), h - 1)
                skip = dist[iy, ix]
        if occ[iy, ix]:
            return t_entry
        # Ray parameter of the next vertical / horizontal cell boundary, from the origin so
        # that no error accumulates along the ray.
        if dx > 0.0:
            tmx = (ix + 1 - gx) * inv_dx
        elif dx < 0.0:
            tmx = (ix - gx) * inv_dx
        else:
            tmx = math.inf
        if dy > 0.0:
            tmy = (iy + 1 - gy) * inv_dy
        elif dy < 0.0:
            tmy = (iy - gy) * inv_dy
        else:
            tmy = math.inf
        if tmx < tmy:
            t_entry = max(t_entry, tmx)
            ix += sx
        elif tmy < tmx:
            t_entry = max(t_entry, tmy)
            iy += sy
        else:
            # The ray passes exactly through a cell corner: the two cells that share only
            # that corner count as touched, so a diagonal wall does not leak.
            t_entry = max(t_entry, tmx)
            if t_entry > rmax:
                return math.inf
            jx = ix + sx
            jy = iy + sy
            if 0 <= jx < w and occ[iy, jx]:
                return t_entry
            if 0 <= jy < h and occ[jy, ix]:
                return t_entry
            ix = jx
            iy = jy
        if t_entry > rmax:
            return math.inf
        if ix < 0 or ix >= w or iy < 0 or iy >= h:
            return math.inf


@njit(cache=True)
def _cast_rays_kernel(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    gx: float,
    gy: float,
    angles: NDArray[np.float64],
    rmax_cells: float,
    resolution: float,
) -> NDArray[np.float64]:
    n = angles.shape[0]
    out = np.empty(n, dtype=np.float64)
    for i in range(n):
        t = _cast_one(occ, dist, gx, gy, math.cos(angles[i]), math.sin(angles[i]), rmax_cells)
        out[i] = t * resolution
    return out


def _as_origin(origin_xy: ArrayLike) -> tuple[float, float]:
    o = np.asarray(origin_xy, dtype=np.float64).reshape(-1)
    if o.shape != (2,):
        raise ValueError(f"origin_xy must have shape (2,), got {np.shape(origin_xy)}")
    if not np.all(np.isfinite(o)):
        raise ValueError(f"origin_xy must be finite, got {o.tolist()}")
    return float(o[0]), float(o[1])


_NO_FIELD = np.zeros((0, 0), dtype=np.float32)


def skip_field(occupied: NDArray[np.bool_]) -> NDArray[np.float32]:
    """(H, W) float32 free radius of each cell, in cells: the distance between the cell's
    square and the nearest occupied cell's square (``min |d| - 1`` per axis, clipped at 0),
    minus a small safety margin, rounded down and capped at H + W: the acceleration field
    for :func:`cast_rays` and :func:`simulate_scan`.

    Computed exactly as the centre-to-centre distance to the nearest cell of the occupied
    set dilated by its 8 neighbours: for an occupied cell offset by ``(dx, dy)``, the
    nearest dilated centre is offset by ``(max(|dx| - 1, 0), max(|dy| - 1, 0))``."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    dil = occ.copy()
    dil[1:, :] |= occ[:-1, :]
    dil[:-1, :] |= occ[1:, :]
    rows = dil.copy()
    dil[:, 1:] |= rows[:, :-1]
    dil[:, :-1] |= rows[:, 1:]
    d = distance_to_features(dil, resolution=1.0)
    d = np.clip(np.minimum(d, float(h + w)) - _FIELD_MARGIN, 0.0, None)
    f = d.astype(np.float32)
    over = f.astype(np.float64) > d
    f[over] = np.nextafter(f[over], np.float32(0.0))
    return f


def cast_rays(
    occupied: NDArray[np.bool_],
    geometry: GridGeometry,
    origin_xy: ArrayLike,
    angles_world: ArrayLike,
    range_max: float,
    *,
    distance_cells: NDArray[np.float32] | None = None,
) -> NDArray[np.float64]:
    """Cast rays through an occupancy grid with an exact cell traversal.

    ``distance_cells`` (optional, (H, W) float32 from :func:`skip_field`) lets rays jump
    through open space; the ranges are the same, several times faster in open maps.

    Args:
        occupied: (H, W) bool, True = blocks the beam; ``occupied[iy, ix]``, row 0 at origin.
        geometry: placement of the grid (its ``height, width`` must equal ``occupied.shape``).
        origin_xy: (2,) ray origin in world metres (may lie outside the map).
        angles_world: (N,) ray directions in world radians.
        range_max: largest distance to report, m (> 0; ``inf`` allowed).

    Returns:
        (N,) float64 distances in metres from the origin to the boundary of the first occupied
        cell along each ray (a ray through a cell corner also hits the two cells sharing only
        that corner), ``inf`` when none is hit within ``range_max``, ``0.0`` when the origin
        is in an occupied cell, ``nan`` for a non-finite angle. Cells outside the map are free.
    """
    occ = np.ascontiguousarray(occupied, dtype=np.bool_)
    if occ.shape != (geometry.height, geometry.width):
        raise ValueError(
            f"occupied has shape {occ.shape}, geometry expects "
            f"({geometry.height}, {geometry.width})"
        )
    rmax = float(range_max)
    if math.isnan(rmax) or rmax <= 0:
        raise ValueError(f"range_max must be > 0, got {range_max!r}")
    ox, oy = _as_origin(origin_xy)
    ang = np.ascontiguousarray(angles_world, dtype=np.float64).reshape(-1)
    res = float(geometry.resolution)
    gx = (ox - geometry.origin_x) / res
    gy = (oy - geometry.origin_y) / res
    dist = _NO_FIELD if distance_cells is None else distance_cells
    if dist.shape[0] and dist.shape != occ.shape:
        raise ValueError(f"distance_cells has shape {dist.shape}, expected {occ.shape}")
    out: NDArray[np.float64] = _cast_rays_kernel(occ, dist, gx, gy, ang, rmax / res, res)
    return out


def ray_disc_intersections(
    origin_xy: ArrayLike,
    angles_world: ArrayLike,
    centres: ArrayLike,
    radii: ArrayLike,
) -> NDArray[np.float64]:
    """Nearest intersection of each ray with any of a set of discs.

    Args:
        origin_xy: (2,) ray origin, m.
        angles_world: (N,) ray directions, rad.
        centres: (K, 2) disc centres, m.
        radii: (K,) disc radii, m.

    Returns:
        (N,) float64 distance (m) to the nearest disc boundary ahead of the origin (a tangent
        ray counts as a hit), ``inf`` if no disc is hit, and ``0.0`` for every ray when the
        origin lies inside or on a disc.
    """
    ox, oy = _as_origin(origin_xy)
    ang = np.asarray(angles_world, dtype=np.float64).reshape(-1)
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    if r.shape[0] != c.shape[0]:
        raise ValueError(f"got {c.shape[0]} disc centres but {r.shape[0]} radii")
    if c.shape[0] == 0:
        return np.full(ang.shape[0], np.inf)
    out: NDArray[np.float64] = _ray_disc_kernel(
        ox, oy, np.ascontiguousarray(ang), c[:, 0].copy(), c[:, 1].copy(), np.ascontiguousarray(r)
    )
    return out


@njit(cache=True)
def _ray_disc_kernel(
    ox: float,
    oy: float,
    angles: NDArray[np.float64],
    cx: NDArray[np.float64],
    cy: NDArray[np.float64],
    radii: NDArray[np.float64],
) -> NDArray[np.float64]:
    n = angles.shape[0]
    k = cx.shape[0]
    out = np.full(n, np.inf)
    fx = ox - cx  # (K,) origin relative to each centre
    fy = oy - cy
    cc = fx * fx + fy * fy - radii * radii  # (K,) > 0 when the origin is outside the disc
    for j in range(k):
        if cc[j] <= 0.0:
            out[:] = 0.0
            return out
    for i in range(n):
        ux = math.cos(angles[i])
        uy = math.sin(angles[i])
        best = math.inf
        for j in range(k):
            b = ux * fx[j] + uy * fy[j]
            if not b < 0.0:  # centre not ahead (or NaN direction)
                continue
            disc = b * b - cc[j]
            if not disc >= 0.0:  # ray misses the disc
                continue
            # smaller root of t^2 + 2 b t + cc = 0, in cancellation-free form
            t = cc[j] / (math.sqrt(disc) - b)
            if t < best:
                best = t
        out[i] = best
    return out
