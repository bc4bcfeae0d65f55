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

This module holds the precomputed parts (JPS+): the per-cell jump distances
(:func:`jump_tables`), the successor pruning per arrival move (:data:`JPS_PRUNE`) and the
expansion of a jump-point chain into cells (:func:`fill_jumps`). The search itself, including
the O(1) jump (look up the distance; stop at the goal, or turn off a diagonal towards it, when
the jump passes it), runs inside :func:`planner.astar._search_run`.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray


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


_DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1))


@nb.njit(cache=True)
def straight_jump_table(factor: NDArray[np.float64], w: int, h: int) -> NDArray[np.int32]:
    """Precomputed straight jumps (the JPS+ idea), (4, H*W) int32 for E, N, W, S.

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
        return 0 if dx > 0 else 2
    return 1 if dy > 0 else 3


@nb.njit(cache=True)
def jump_tables(factor: NDArray[np.float64], w: int, h: int) -> NDArray[np.int32]:
    """All jump distances, (H*W, 8) int32, cell-major so that one expansion reads one cache
    line: columns 0-3 straight (E, N, W, S), 4-7 diagonal (NE, NW, SW, SE), same sign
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


#: Moves, in the kernel's order E, N, W, S, NE, NW, SW, SE (the columns of the jump table).
MOVE_DX = np.array([1, 0, -1, 0, 1, -1, -1, 1], dtype=np.int64)
MOVE_DY = np.array([0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)

#: Successor moves JPS keeps for a node entered by move k (index 8: the start, all moves),
#: as bit masks over the moves above; ANDed with the cell's allowed moves. Entered straight
#: along x: ahead, the two diagonals ahead and the two sides (without corner cutting a side
#: cell cannot be reached diagonally from behind); diagonally: the diagonal and its two
#: components.
JPS_PRUNE = np.array(
    [
        0b10011011,  # E: E, N, S, NE, SE
        0b00110111,  # N: N, E, W, NE, NW
        0b01101110,  # W: W, N, S, NW, SW
        0b11001101,  # S: S, E, W, SW, SE
        0b00010011,  # NE: N, E, NE
        0b00100110,  # NW: N, W, NW
        0b01001100,  # SW: S, W, SW
        0b10001001,  # SE: S, E, SE
        0b11111111,  # start
    ],
    dtype=np.uint8,
)


@nb.njit(cache=True, inline="always")
def _sign(v: int) -> int:
    return (v > 0) - (v < 0)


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
