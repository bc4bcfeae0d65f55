"""Jump Point Search: exact A* for uniform-cost 8-connected grids without corner cutting.

Harabor & Grastien, "Online Graph Pruning for Pathfinding on Grid Maps" (AAAI 2011), with the
rules for grids where a diagonal step needs both orthogonal neighbours free (Harabor &
Grastien, "Improving Jump Point Search", ICAPS 2014, sec. 2). JPS expands only "jump points";
the path cost and optimality are those of plain A* with the same heuristic (the tests compare
both on every Moving AI scenario and on random grids). It applies when every traversable cell
has the same traversal factor (plain geometric planning, or a costmap with no decaying
inflation); :class:`planner.astar.GridSearch` picks it automatically.

Jump rules used here (no corner cutting):

* straight move along x from ``(x, y)``: ``(x, y)`` is a jump point if ``(x, y +- 1)`` is free
  while ``(x - dx, y +- 1)`` is blocked (the side cell cannot be reached diagonally from
  behind); along y symmetrically;
* diagonal move: ``(x, y)`` is a jump point if a straight jump along either component finds
  one; the diagonal continues only while both orthogonal neighbours are free;
* the goal is always a jump point.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from planner.astar_heap import heap_pop, heap_push_or_decrease

_OCT = 1.4142135623730951 - 1.0


@nb.njit(cache=True, inline="always")
def _free(factor: NDArray[np.float64], w: int, h: int, x: int, y: int) -> bool:
    return 0 <= x < w and 0 <= y < h and factor[y * w + x] >= 0.0


@nb.njit(cache=True, inline="always")
def _is_jump_straight(
    factor: NDArray[np.float64], w: int, h: int, x: int, y: int, dx: int, dy: int
) -> bool:
    """True if free cell (x, y), entered along the straight direction (dx, dy), is a jump point."""
    if dx != 0:
        return (_free(factor, w, h, x, y - 1) and not _free(factor, w, h, x - dx, y - 1)) or (
            _free(factor, w, h, x, y + 1) and not _free(factor, w, h, x - dx, y + 1)
        )
    return (_free(factor, w, h, x - 1, y) and not _free(factor, w, h, x - 1, y - dy)) or (
        _free(factor, w, h, x + 1, y) and not _free(factor, w, h, x + 1, y - dy)
    )


_DIRS = ((1, 0), (-1, 0), (0, 1), (0, -1))


@nb.njit(cache=True)
def straight_jump_table(factor: NDArray[np.float64], w: int, h: int) -> NDArray[np.int32]:
    """Precomputed straight jumps (the JPS+ idea), (4, H*W) int32 for E, W, N, S.

    For a free cell and a direction, ``v > 0`` means the next jump point along that direction
    is ``v`` cells away; ``v <= 0`` means there is none before a wall and the last free cell
    is ``-v`` cells away. Straight jumps then cost O(1) instead of a scan.
    """
    table = np.zeros((4, w * h), dtype=np.int32)
    for d in range(4):
        dx = _DIRS[d][0]
        dy = _DIRS[d][1]
        if dy == 0:
            for y in range(h):
                xs = range(w - 1, -1, -1) if dx > 0 else range(w)
                for x in xs:
                    i = y * w + x
                    if factor[i] < 0.0:
                        continue
                    nx = x + dx
                    if not _free(factor, w, h, nx, y):
                        table[d, i] = 0
                    elif _is_jump_straight(factor, w, h, nx, y, dx, 0):
                        table[d, i] = 1
                    else:
                        v = table[d, i + dx]
                        table[d, i] = v + 1 if v > 0 else v - 1
        else:
            for x in range(w):
                ys = range(h - 1, -1, -1) if dy > 0 else range(h)
                for y in ys:
                    i = y * w + x
                    if factor[i] < 0.0:
                        continue
                    ny = y + dy
                    if not _free(factor, w, h, x, ny):
                        table[d, i] = 0
                    elif _is_jump_straight(factor, w, h, x, ny, 0, dy):
                        table[d, i] = 1
                    else:
                        v = table[d, i + dy * w]
                        table[d, i] = v + 1 if v > 0 else v - 1
    return table


_DIAG = ((1, 1), (-1, 1), (-1, -1), (1, -1))


@nb.njit(cache=True, inline="always")
def _straight_dir(dx: int, dy: int) -> int:
    if dx != 0:
        return 0 if dx > 0 else 1
    return 2 if dy > 0 else 3


@nb.njit(cache=True, inline="always")
def _diag_dir(dx: int, dy: int) -> int:
    if dy > 0:
        return 0 if dx > 0 else 1
    return 2 if dx < 0 else 3


@nb.njit(cache=True)
def jump_tables(factor: NDArray[np.float64], w: int, h: int) -> NDArray[np.int32]:
    """All jump distances, (H*W, 8) int32, cell-major so that one expansion reads one cache
    line: columns 0-3 straight (E, W, N, S), 4-7 diagonal (NE, NW, SW, SE), same sign
    convention as :func:`straight_jump_table`.

    A diagonal step is valid when the target and both orthogonal neighbours are free; a
    diagonal cell is a jump point when a straight jump along either component finds one.
    """
    table = np.zeros((w * h, 8), dtype=np.int32)
    table[:, :4] = straight_jump_table(factor, w, h).T
    for d in range(4):
        dx = _DIAG[d][0]
        dy = _DIAG[d][1]
        sx = _straight_dir(dx, 0)
        sy = _straight_dir(0, dy)
        ys = range(h - 1, -1, -1) if dy > 0 else range(h)
        for y in ys:
            xs = range(w - 1, -1, -1) if dx > 0 else range(w)
            for x in xs:
                i = y * w + x
                if factor[i] < 0.0:
                    continue
                if not (
                    _free(factor, w, h, x + dx, y + dy)
                    and _free(factor, w, h, x + dx, y)
                    and _free(factor, w, h, x, y + dy)
                ):
                    table[i, 4 + d] = 0
                    continue
                n = i + dx + dy * w
                if table[n, sx] > 0 or table[n, sy] > 0:
                    table[i, 4 + d] = 1
                else:
                    v = table[n, 4 + d]
                    table[i, 4 + d] = v + 1 if v > 0 else v - 1
    return table


@nb.njit(cache=True)
def _jump(table: NDArray[np.int32], w: int, cur: int, dx: int, dy: int, goal: int) -> int:
    """O(1) jump from ``cur`` along (dx, dy): the next jump point (or the goal) or -1."""
    cx = cur % w
    cy = cur // w
    gx = goal % w
    gy = goal // w
    if dx == 0 or dy == 0:
        v = table[cur, _straight_dir(dx, dy)]
        reach = v if v > 0 else -v
        if dx != 0:
            if gy == cy and 0 < (gx - cx) * dx <= reach:
                return goal
        elif gx == cx and 0 < (gy - cy) * dy <= reach:
            return goal
        return cur + v * (dx + dy * w) if v > 0 else -1
    dd = table[cur, 4 + _diag_dir(dx, dy)]
    reach = dd if dd > 0 else -dd
    ax = (gx - cx) * dx
    ay = (gy - cy) * dy
    if ax > 0 and ay > 0:
        m = ax if ax < ay else ay
        if m <= reach and (dd <= 0 or m < dd):
            tx = cx + m * dx
            ty = cy + m * dy
            t = ty * w + tx
            if t == goal:
                return goal
            if ty == gy:
                v = table[t, _straight_dir(dx, 0)]
                if (gx - tx) * dx <= (v if v > 0 else -v):
                    return t
            else:
                v = table[t, _straight_dir(0, dy)]
                if (gy - ty) * dy <= (v if v > 0 else -v):
                    return t
    return cur + dd * (dx + dy * w) if dd > 0 else -1


@nb.njit(cache=True, inline="always")
def _sign(v: int) -> int:
    return (v > 0) - (v < 0)


@nb.njit(cache=True)
def jps_run(
    factor: NDArray[np.float64],
    table: NDArray[np.int32],
    width: int,
    height: int,
    goal: int,
    unit: float,
    kind: int,
    weight: float,
    budget: int,
    state: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
    scalars: NDArray[np.int64],
    order: NDArray[np.int32],
) -> int:
    """Run JPS from the state set up by ``astar._search_init``; same contract as A*'s run.

    ``unit`` is the common traversal factor of every free cell. Returns 0 found, 1 exhausted,
    2 budget used up. ``parent`` links jump points (fill the cells in between afterwards).
    """
    record = order.shape[0] > 0
    gx = goal % width
    gy = goal // width
    size = scalars[0]
    done = 0
    status = 1
    cand_x = np.empty(8, dtype=np.int64)
    cand_y = np.empty(8, dtype=np.int64)
    while size > 0:
        if done >= budget:
            status = 2
            break
        cur, size = heap_pop(size, heap_node, heap_f, heap_h, pos)
        state[cur] = 2
        done += 1
        if record:
            order[scalars[2]] = cur
            scalars[2] += 1
        if cur == goal:
            status = 0
            break
        cx = cur % width
        cy = cur // width
        p = parent[cur]
        nc = 0
        if p < 0:
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    if dx == 0 and dy == 0:
                        continue
                    if not _free(factor, width, height, cx + dx, cy + dy):
                        continue
                    if (
                        dx != 0
                        and dy != 0
                        and not (
                            _free(factor, width, height, cx + dx, cy)
                            and _free(factor, width, height, cx, cy + dy)
                        )
                    ):
                        continue
                    cand_x[nc] = cx + dx
                    cand_y[nc] = cy + dy
                    nc += 1
        else:
            dx = _sign(cx - p % width)
            dy = _sign(cy - p // width)
            if dx != 0 and dy != 0:
                fy = _free(factor, width, height, cx, cy + dy)
                fx = _free(factor, width, height, cx + dx, cy)
                if fy:
                    cand_x[nc] = cx
                    cand_y[nc] = cy + dy
                    nc += 1
                if fx:
                    cand_x[nc] = cx + dx
                    cand_y[nc] = cy
                    nc += 1
                if fx and fy and _free(factor, width, height, cx + dx, cy + dy):
                    cand_x[nc] = cx + dx
                    cand_y[nc] = cy + dy
                    nc += 1
            elif dx != 0:
                fn = _free(factor, width, height, cx + dx, cy)
                fu = _free(factor, width, height, cx, cy + 1)
                fd = _free(factor, width, height, cx, cy - 1)
                if fn:
                    cand_x[nc] = cx + dx
                    cand_y[nc] = cy
                    nc += 1
                    if fu and _free(factor, width, height, cx + dx, cy + 1):
                        cand_x[nc] = cx + dx
                        cand_y[nc] = cy + 1
                        nc += 1
                    if fd and _free(factor, width, height, cx + dx, cy - 1):
                        cand_x[nc] = cx + dx
                        cand_y[nc] = cy - 1
                        nc += 1
                if fu:
                    cand_x[nc] = cx
                    cand_y[nc] = cy + 1
                    nc += 1
                if fd:
                    cand_x[nc] = cx
                    cand_y[nc] = cy - 1
                    nc += 1
            else:
                fn = _free(factor, width, height, cx, cy + dy)
                fr = _free(factor, width, height, cx + 1, cy)
                fl = _free(factor, width, height, cx - 1, cy)
                if fn:
                    cand_x[nc] = cx
                    cand_y[nc] = cy + dy
                    nc += 1
                    if fr and _free(factor, width, height, cx + 1, cy + dy):
                        cand_x[nc] = cx + 1
                        cand_y[nc] = cy + dy
                        nc += 1
                    if fl and _free(factor, width, height, cx - 1, cy + dy):
                        cand_x[nc] = cx - 1
                        cand_y[nc] = cy + dy
                        nc += 1
                if fr:
                    cand_x[nc] = cx + 1
                    cand_y[nc] = cy
                    nc += 1
                if fl:
                    cand_x[nc] = cx - 1
                    cand_y[nc] = cy
                    nc += 1
        gc = g[cur]
        for i in range(nc):
            jp = _jump(table, width, cur, cand_x[i] - cx, cand_y[i] - cy, goal)
            if jp < 0:
                continue
            if state[jp] == 2:
                continue
            jx = jp % width
            jy = jp // width
            ax = abs(jx - cx)
            ay = abs(jy - cy)
            step = (_OCT * min(ax, ay) + max(ax, ay)) * unit
            size = heap_push_or_decrease(
                jp,
                jx,
                jy,
                gc + step,
                cur,
                gx,
                gy,
                kind,
                weight * unit,
                state,
                g,
                parent,
                heap_node,
                heap_f,
                heap_h,
                pos,
                size,
            )
    scalars[0] = size
    scalars[1] += done
    return status


@nb.njit(cache=True)
def fill_jumps(jumps: NDArray[np.int64], width: int) -> NDArray[np.int64]:
    """Expand a chain of jump points (straight or diagonal legs) into every cell on the way."""
    n = jumps.shape[0]
    if n == 0:
        return jumps.copy()
    total = 1
    for i in range(1, n):
        ax = abs(jumps[i] % width - jumps[i - 1] % width)
        ay = abs(jumps[i] // width - jumps[i - 1] // width)
        total += max(ax, ay)
    out = np.empty(total, dtype=np.int64)
    out[0] = jumps[0]
    k = 1
    for i in range(1, n):
        x0 = jumps[i - 1] % width
        y0 = jumps[i - 1] // width
        x1 = jumps[i] % width
        y1 = jumps[i] // width
        sx = _sign(x1 - x0)
        sy = _sign(y1 - y0)
        steps = max(abs(x1 - x0), abs(y1 - y0))
        for s in range(1, steps + 1):
            out[k] = (y0 + sy * s) * width + (x0 + sx * s)
            k += 1
    return out
