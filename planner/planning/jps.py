"""Jump Point Search: exact A* for uniform-cost 8-connected grids without corner cutting.

Harabor & Grastien, "Online Graph Pruning for Pathfinding on Grid Maps" (AAAI 2011), with the
rules for grids where a diagonal step needs both orthogonal neighbours free (Harabor &
Grastien, "Improving Jump Point Search", ICAPS 2014, sec. 2). JPS expands only "jump points";
the path cost and optimality are those of plain A* with the same heuristic (the tests compare
both on every Moving AI scenario and on random grids). It applies when every traversable cell
has the same traversal factor (plain geometric planning, or a costmap with no decaying
inflation); :class:`planner.planning.grid_search.GridSearch` picks it automatically.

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
the jump passes it), runs inside :func:`planner.planning.grid_search._search_run`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb

#: Longest map side JPS handles (its jump distances are int16).
JPS_MAX_SIDE = 32767


#: Moves, in the kernel's order E, N, W, S, NE, NW, SW, SE (the columns of the jump table).
MOVE_DX = np.array([1, 0, -1, 0, 1, -1, -1, 1], dtype=np.int64)
MOVE_DY = np.array([0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)


@nb.njit(cache=True)
def _jump_tables(pad: NDArray[np.bool_], w: int, h: int) -> NDArray[np.int16]:
    # pad: (h + 2, w + 2), free cells, with a blocked border; cell (x, y) is pad[y + 1, x + 1]
    table = np.zeros((w * h, 8), dtype=np.int16)
    for k in range(8):  # straight moves first: the diagonal rule reads them
        dx = MOVE_DX[k]
        dy = MOVE_DY[k]
        sx = abs(dy)  # a side of a straight move
        sy = abs(dx)
        # visit the cell ahead first
        ys = range(h - 1, -1, -1) if dy > 0 else range(h)
        for y in ys:
            xs = range(w - 1, -1, -1) if dx > 0 else range(w)
            for x in xs:
                if not pad[y + 1, x + 1]:
                    continue
                i = y * w + x
                nx = x + dx
                ny = y + dy
                if not pad[ny + 1, nx + 1] or (
                    k >= 4 and not (pad[y + 1, nx + 1] and pad[ny + 1, x + 1])
                ):
                    continue  # 0: blocked right away
                n = ny * w + nx
                if k < 4:
                    jump = (
                        pad[ny + sy + 1, nx + sx + 1]
                        and not pad[ny + sy - dy + 1, nx + sx - dx + 1]
                    ) or (
                        pad[ny - sy + 1, nx - sx + 1]
                        and not pad[ny - sy - dy + 1, nx - sx - dx + 1]
                    )
                else:
                    jump = table[n, 0 if dx > 0 else 2] > 0 or table[n, 1 if dy > 0 else 3] > 0
                if jump:
                    table[i, k] = 1
                else:
                    v = table[n, k]
                    table[i, k] = v + 1 if v > 0 else v - 1
    return table


def jump_tables(factor: NDArray[np.float64], w: int, h: int) -> NDArray[np.int16]:
    """All jump distances (the JPS+ idea), (H*W, 8) int16, cell-major so that one expansion
    reads one cache line; columns are the moves E, N, W, S, NE, NW, SW, SE (:data:`MOVE_DX`).

    For a free cell and a move, ``v > 0`` means the next jump point that way is ``v`` cells
    away; ``v <= 0`` means there is none before a wall and the last free cell is ``-v`` cells
    away. A diagonal step is valid when the target and both orthogonal neighbours are free; a
    diagonal cell is a jump point when a straight jump along either component finds one.

    Raises:
        ValueError: a side longer than ``JPS_MAX_SIDE`` (32767; the distances are int16).
    """
    if max(w, h) > JPS_MAX_SIDE:
        raise ValueError(f"jump tables need sides <= {JPS_MAX_SIDE} cells, got {w}x{h}")
    pad = np.zeros((h + 2, w + 2), dtype=np.bool_)
    pad[1:-1, 1:-1] = (factor >= 0.0).reshape(h, w)
    return _jump_tables(pad, w, h)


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
