"""The fast laser path: the grid's exposed cell edges merged into wall segments once per
map (:class:`RayCaster`) and, per scan, every beam intersected with the front-facing segments
in range whose angular extent covers it (:func:`_scan_walls`), with the cell walk's own
boundary formula, so the hits are the same as :func:`planner.sim.cell_walk.cast_rays`'s
(tested on random maps and poses) at several times the speed.

Units: cells (segment coordinates and distances) and radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.kernels import njit

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _wall_segments(occ: NDArray[np.bool_]) -> NDArray[np.float64]:
    """(S, 5) exposed cell edges of ``occ`` merged into maximal runs, in cells:
    ``axis`` (0: a vertical edge at x = c, 1: a horizontal edge at y = c), ``c``, ``lo``,
    ``hi`` (the run's extent along the other axis) and ``facing`` (+1: the occupied side is
    the positive side, so only rays moving in +axis direction enter through it; -1: the
    negative side). Cells outside the map are free, so occupied border cells have edges on
    the map border."""
    h, w = occ.shape
    cap = 64
    out = np.empty((cap, 5), dtype=np.float64)
    n = 0
    for axis in range(2):
        lines = w + 1 if axis == 0 else h + 1
        along = h if axis == 0 else w
        for c in range(lines):
            run_start = -1
            run_face = 0
            for k in range(along + 1):
                face = 0
                if k < along:
                    if axis == 0:
                        neg = occ[k, c - 1] if c >= 1 else False
                        pos = occ[k, c] if c < w else False
                    else:
                        neg = occ[c - 1, k] if c >= 1 else False
                        pos = occ[c, k] if c < h else False
                    if pos and not neg:
                        face = 1
                    elif neg and not pos:
                        face = -1
                if face != run_face:
                    if run_face != 0:
                        if n == cap:
                            bigger = np.empty((cap * 2, 5), dtype=np.float64)
                            bigger[:n] = out[:n]
                            out = bigger
                            cap *= 2
                        out[n, 0] = axis
                        out[n, 1] = c
                        out[n, 2] = run_start
                        out[n, 3] = k
                        out[n, 4] = run_face
                        n += 1
                    run_start = k
                    run_face = face
    return out[:n].copy()


@njit(cache=True)
def _bucket_segments(
    segs: NDArray[np.float64], h: int, w: int, tile: int
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The segments cut at every multiple of ``tile`` along their length and sorted by the
    ``tile`` x ``tile`` block that holds them (block ``(c // tile, lo // tile)`` in the
    segment's own axes): ``(pieces, ptr)``, block ``b = by * tw + bx``'s pieces
    ``pieces[ptr[b]:ptr[b + 1]]`` with ``tw = ceil(w / tile) + 1``. Every piece is in
    exactly one block, and a piece within distance r of a point lies in a block of the
    point's [x - r, x + r] x [y - r, y + r] box."""
    tw = (w + tile - 1) // tile + 1
    th = (h + tile - 1) // tile + 1
    nb = tw * th
    m = 0
    for s in range(segs.shape[0]):
        lo = int(segs[s, 2])
        hi = int(segs[s, 3])
        m += (hi - 1) // tile - lo // tile + 1
    pieces = np.empty((m, 5), dtype=np.float64)
    block = np.empty(m, dtype=np.int64)
    j = 0
    for s in range(segs.shape[0]):
        c = int(segs[s, 1])
        lo = int(segs[s, 2])
        hi = int(segs[s, 3])
        k = lo
        while k < hi:
            e = min((k // tile + 1) * tile, hi)
            pieces[j, 0] = segs[s, 0]
            pieces[j, 1] = c
            pieces[j, 2] = k
            pieces[j, 3] = e
            pieces[j, 4] = segs[s, 4]
            if segs[s, 0] == 0.0:
                block[j] = (k // tile) * tw + c // tile
            else:
                block[j] = (c // tile) * tw + k // tile
            j += 1
            k = e
    order = np.argsort(block, kind="mergesort")
    ptr = np.zeros(nb + 1, dtype=np.int64)
    for q in range(m):
        ptr[block[q] + 1] += 1
    for q in range(nb):
        ptr[q + 1] += ptr[q]
    return pieces[order].copy(), ptr


class RayCaster:
    """The static map prepared for fast scans (build once per map, reuse for every scan).

    Holds the occupancy, its exposed cell edges merged into wall segments (a house map has
    about a hundred), the segments bucketed in 32 x 32-cell tiles, and the free-radius field
    (:func:`skip_field`). A scan then intersects each beam with the few front-facing wall
    segments within ``range_max`` whose angular extent covers it (one compiled call per
    scan), instead of walking the cells; the distance along a beam to a vertical wall at
    ``x = c`` is ``(c - gx) / dx``, the same formula (and bits) the cell walk uses when it
    enters that cell, so the ranges equal :func:`cast_rays`'s within float rounding at
    cell corners (a beam within 1e-9 cells of a wall's end counts as a hit there; the walk
    counts it only through the exact corner).

    Args:
        occupied: (H, W) bool, True = blocks the beam; ``occupied[iy, ix]``.

    Example::

        from planner.sim.lidar import LaserConfig, simulate_scan
        from planner.types import Pose2D

        caster = RayCaster(grid.occupied_mask())
        scan = simulate_scan(grid.occupied_mask(), grid.geometry, Pose2D(1.0, 2.0, 0.0),
                             LaserConfig(), caster=caster)
    """

    TILE = 32

    def __init__(self, occupied: NDArray[np.bool_]) -> None:
        occ = np.ascontiguousarray(occupied, dtype=np.bool_)
        if occ.ndim != 2:
            raise ValueError(f"occupied must be 2-D, got shape {occ.shape}")
        self.occupied = occ
        self.segments, self.tile_ptr = _bucket_segments(
            _wall_segments(occ), occ.shape[0], occ.shape[1], self.TILE
        )

    @property
    def shape(self) -> tuple[int, int]:
        h, w = self.occupied.shape
        return int(h), int(w)


#: A beam within this many cells of a wall segment's end counts as hitting it (so rounding
#: at a corner can never let a beam leak between two diagonal cells).
_END_EPS = 1e-9


@njit(cache=True)
def _scan_walls(
    occ: NDArray[np.bool_],
    segs: NDArray[np.float64],
    tile_ptr: NDArray[np.int64],
    tile: int,
    gx: float,
    gy: float,
    ux: NDArray[np.float64],
    uy: NDArray[np.float64],
    heading: float,
    angle_min: float,
    inc: float,
    full: bool,
    rmax_cells: float,
    best: NDArray[np.float64],
) -> None:
    """Fill ``best`` (N,) with each beam's grid distance (cells) to the nearest wall, ``inf``
    beyond ``rmax_cells``; ``(ux, uy)`` are the (N,) world beam directions, the beams at
    ``heading + angle_min + i * inc``."""
    h, w = occ.shape
    n = ux.shape[0]
    best[:] = np.inf
    fx = math.floor(gx)
    fy = math.floor(gy)
    if 0.0 <= fx < w and 0.0 <= fy < h and occ[int(fy), int(fx)]:
        best[:] = 0.0
        return
    tw = (w + tile - 1) // tile + 1
    th = (h + tile - 1) // tile + 1
    bx0 = max(int(math.floor((gx - rmax_cells) / tile)), 0)
    bx1 = min(int(math.floor((gx + rmax_cells) / tile)), tw - 1)
    by0 = max(int(math.floor((gy - rmax_cells) / tile)), 0)
    by1 = min(int(math.floor((gy + rmax_cells) / tile)), th - 1)
    r2 = rmax_cells * rmax_cells
    for by in range(by0, by1 + 1):
        for bx in range(bx0, bx1 + 1):
            b = by * tw + bx
            for s in range(tile_ptr[b], tile_ptr[b + 1]):
                axis = segs[s, 0]
                c = segs[s, 1]
                lo = segs[s, 2]
                hi = segs[s, 3]
                face = segs[s, 4]
                if axis == 0.0:
                    oc = gx
                    oa = gy
                else:
                    oc = gy
                    oa = gx
                # front-facing: the origin is on the free side of the wall's line
                if face * (c - oc) <= 0.0:
                    continue
                da = max(lo - oa, 0.0, oa - hi)
                if (c - oc) * (c - oc) + da * da > r2:
                    continue
                # candidate beams: directions between the segment's two ends, +-1 beam
                if axis == 0.0:
                    a0 = math.atan2(lo - gy, c - gx)
                    a1 = math.atan2(hi - gy, c - gx)
                else:
                    a0 = math.atan2(c - gy, lo - gx)
                    a1 = math.atan2(c - gy, hi - gx)
                span = a1 - a0
                if span > math.pi:
                    span -= _TWO_PI
                elif span < -math.pi:
                    span += _TWO_PI
                if span < 0.0:
                    a0 = a1
                    span = -span
                rel = (a0 - heading - angle_min) % _TWO_PI
                for wrap in range(1 if full else 2):
                    start = rel - wrap * _TWO_PI
                    k0 = int(math.floor(start / inc)) - 1
                    k1 = int(math.ceil((start + span) / inc)) + 1
                    if not full:
                        k0 = max(k0, 0)
                        k1 = min(k1, n - 1)
                    for k in range(k0, k1 + 1):
                        i = k % n
                        if axis == 0.0:
                            d = ux[i]
                            e = uy[i]
                        else:
                            d = uy[i]
                            e = ux[i]
                        if face * d <= 0.0:
                            continue
                        # the cell walk's formula for entering across this boundary
                        t = (c - oc) * (1.0 / d)
                        if not t < best[i]:
                            continue
                        a = oa + t * e
                        if lo - _END_EPS <= a <= hi + _END_EPS:
                            best[i] = t
    for i in range(n):
        if best[i] > rmax_cells:
            best[i] = math.inf
