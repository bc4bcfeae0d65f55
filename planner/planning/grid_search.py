"""The grid search kernel: A* (and Jump Point Search) over per-cell traversal factors.

The kernel (numba, cached on disk) searches a flat array of per-cell traversal factors:
``factor[i] < 0`` marks a blocked cell, otherwise stepping *into* cell ``i`` costs
``step * factor[i]`` with ``step`` 1 (orthogonal) or sqrt(2) (diagonal); the global planner
(:mod:`planner.planning.global_planner`) builds the factors from a costmap. Since every factor
is >= 1, the octile heuristic (``(sqrt(2) - 1) * min(dx, dy) + max(dx, dy)``) is admissible
and weight 1.0 returns optimal paths; weight ``w`` bounds the cost by ``w`` times the optimum.

Open list (:mod:`planner.planning.open_list`): a radix heap when the popped f values cannot
decrease (weight <= 1 with a consistent heuristic; ties pop last in, first out), else an
indexed binary heap ordered by ``f`` then by ``h``. Either way ties break the same way on every
run. On uniform-cost grids searched 8-connected without corner cutting the same kernel runs
Jump Point Search (:mod:`planner.planning.jps`). Every open-list and jump operation is written
out inside the one kernel (see :mod:`planner.planning.open_list` for why).

Example::

    w, h = 30, 20
    factor = np.ones(w * h)                  # step cost factors (>= 1; inf = blocked)
    factor[5 * w + 3 : 5 * w + 27] = np.inf  # a wall on row 5
    search = GridSearch(factor, width=w, height=h)
    cells, cost, expansions, _ = search.search(2 * w + 15, 12 * w + 15)   # flat cell indices
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.errors import PlannerCancelled, PlannerTimedOut
from planner.planning.jps import JPS_MAX_SIDE, JPS_PRUNE, MOVE_DX, MOVE_DY, fill_jumps, jump_tables
from planner.planning.open_list import NUM_BUCKETS, float_key, heap_less, radix_bucket

Heuristic = Literal["octile", "euclidean", "manhattan"]
_HEURISTICS: dict[str, int] = {"octile": 0, "euclidean": 1, "manhattan": 2}
OpenList = Literal["auto", "radix", "binary"]

SQRT2 = math.sqrt(2.0)

#: Jump Point Search keeps 8 int16 jump distances per cell (16 B/cell); above this size, or
#: on a map wider or taller than ``JPS_MAX_SIDE`` cells, the plain A* kernel runs instead.
JPS_MAX_CELLS = 4_000_000

#: Step length of each move (kernel order E, N, W, S, NE, NW, SW, SE).
_MOVE_STEP = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])

_EMPTY_BINARY = (
    np.empty(0, dtype=np.int32),
    np.empty(0, dtype=np.float64),
    np.empty(0, dtype=np.float64),
    np.empty(0, dtype=np.int32),
)
_EMPTY_RADIX = (
    np.empty(0, dtype=np.uint64),
    np.empty(0, dtype=np.int32),
    np.empty(0, dtype=np.int32),
    np.empty(0, dtype=np.int32),
)
_NO_TABLE = np.zeros((0, 8), dtype=np.int16)

#: ``(heap_node, heap_f, heap_h, pos, key, rhead, rnext, rprev)`` of both open lists.
_OpenLists = tuple[
    NDArray[np.int32],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int32],
    NDArray[np.uint64],
    NDArray[np.int32],
    NDArray[np.int32],
    NDArray[np.int32],
]

# Kernel status codes.
FOUND = 0
EXHAUSTED = 1
BUDGET = 2

# Node states (low 2 bits of ``state``; bits 2-5 keep the move that reached the node, which
# JPS prunes by).
_NEW = 0
_OPEN = 1
_CLOSED = 2

# Indices into the kernel's small state vector.
_HEAP_SIZE = 0
_EXPANSIONS = 1
_ORDER_LEN = 2
_LAST_KEY = 3  # radix heap: key of the last popped node (uint64 bits)


def move_mask(
    free: NDArray[np.bool_], *, connectivity: int, corner_cutting: bool
) -> NDArray[np.uint8]:
    """Allowed moves of every cell as bits (E, N, W, S, NE, NW, SW, SE = bits 0..7).

    Args:
        free: (H, W) bool, traversable cells (``data[iy, ix]``).
        connectivity: 4 or 8.
        corner_cutting: allow a diagonal move past a blocked orthogonal neighbour.

    Returns:
        (H*W,) uint8; a bit is set when the target cell is inside the map and free (and, for a
        diagonal without corner cutting, both orthogonal neighbours are free too). Blocked
        cells get 0.
    """
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    h, w = free.shape
    pad = np.zeros((h + 2, w + 2), dtype=np.bool_)
    pad[1:-1, 1:-1] = free
    return _move_mask(pad, w, h, connectivity, corner_cutting)


@nb.njit(cache=True)
def _move_mask(
    pad: NDArray[np.bool_], w: int, h: int, connectivity: int, corner_cutting: bool
) -> NDArray[np.uint8]:
    # pad: (h + 2, w + 2) free cells with a blocked border; cell (x, y) is pad[y + 1, x + 1]
    mask = np.zeros(w * h, dtype=np.uint8)
    eight = connectivity == 8
    for y in range(h):
        below = pad[y]
        row = pad[y + 1]
        above = pad[y + 2]
        for x in range(w):
            e = np.uint8(row[x + 2])
            n = np.uint8(above[x + 1])
            wv = np.uint8(row[x])
            s = np.uint8(below[x + 1])
            m = e | (n << 1) | (wv << 2) | (s << 3)
            if eight:
                ne = np.uint8(above[x + 2])
                nw = np.uint8(above[x])
                sw = np.uint8(below[x])
                se = np.uint8(below[x + 2])
                if not corner_cutting:
                    ne &= n & e
                    nw &= n & wv
                    sw &= s & wv
                    se &= s & e
                m |= (ne << 4) | (nw << 5) | (sw << 6) | (se << 7)
            mask[y * w + x] = m if row[x + 1] else 0
    return mask


@nb.njit(cache=True)
def _factor_summary(factor: NDArray[np.float64]) -> tuple[int, float, float, bool]:
    """``(traversable cells, smallest factor, first factor, all factors equal)``."""
    count = 0
    low = math.inf
    first = -1.0
    equal = True
    for f in factor:
        if f >= 0.0:
            if count == 0:
                first = f
            elif f != first:
                equal = False
            low = min(low, f)
            count += 1
    return count, low, first, equal


# --------------------------------------------------------------------------------------------
# Compiled kernel
# --------------------------------------------------------------------------------------------


@nb.njit(cache=True, inline="always")
def heuristic(x: int, y: int, gx: int, gy: int, kind: int, weight: float) -> float:
    """Weighted distance in cells: kind 0 octile, 1 euclidean, 2 manhattan."""
    dx = abs(x - gx)
    dy = abs(y - gy)
    if kind == 0:
        lo = dx if dx < dy else dy
        hi = dx if dx > dy else dy
        return weight * ((1.4142135623730951 - 1.0) * lo + hi)
    if kind == 1:
        return weight * math.sqrt(dx * dx + dy * dy)
    return weight * (dx + dy)


@nb.njit(cache=True)
def _search_init(
    start: int,
    goal: int,
    width: int,
    kind: int,
    hweight: float,
    radix: bool,
    state: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
    rkey: NDArray[np.uint64],
    rhead: NDArray[np.int32],
    rnext: NDArray[np.int32],
    rprev: NDArray[np.int32],
    scalars: NDArray[np.int64],
) -> None:
    state[:] = 0
    g[start] = 0.0
    parent[start] = -1
    h = heuristic(start % width, start // width, goal % width, goal // width, kind, hweight)
    if radix:
        rhead[:] = -1
        key = float_key(h)
        rkey[start] = key
        rhead[0] = start
        rnext[start] = -1
        rprev[start] = -1
        scalars[_LAST_KEY] = np.int64(key)
    else:
        heap_node[0] = start
        heap_f[0] = h
        heap_h[0] = h
        pos[start] = 0
    state[start] = _OPEN | (8 << 2)  # arrival move 8: JPS keeps every move of the start
    scalars[_HEAP_SIZE] = 1
    scalars[_EXPANSIONS] = 0
    scalars[_ORDER_LEN] = 0


@nb.njit(cache=True)
def _search_run(
    factor: NDArray[np.float64],
    moves: NDArray[np.uint8],
    table: NDArray[np.int16],
    width: int,
    goal: int,
    jps: bool,
    unit: float,
    kind: int,
    hweight: float,
    budget: int,
    radix: bool,
    state: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
    rkey: NDArray[np.uint64],
    rhead: NDArray[np.int32],
    rnext: NDArray[np.int32],
    rprev: NDArray[np.int32],
    scalars: NDArray[np.int64],
    order: NDArray[np.int32],
) -> int:
    """Expand up to ``budget`` nodes from the state ``_search_init`` (or an earlier run) left.

    ``moves`` from :func:`move_mask`; ``unit`` > 0 is the common factor of every free cell
    (then ``factor`` is not read), 0 reads ``factor``; ``hweight`` multiplies the heuristic
    (the search weight, times ``unit`` when there is one); ``jps`` (needs ``unit`` > 0,
    8-connected moves without corner cutting and ``table`` from
    :func:`planner.planning.jps.jump_tables`) expands jump points only. ``radix`` picks the open
    list
    (see :mod:`planner.planning.open_list`). Returns FOUND, EXHAUSTED or BUDGET.
    """
    record = order.shape[0] > 0
    gy = goal // width
    gx = goal - gy * width
    size = scalars[_HEAP_SIZE]
    last = np.uint64(scalars[_LAST_KEY])
    done = 0
    status = EXHAUSTED
    offset = np.array(
        [1, width, -1, -width, width + 1, width - 1, -width - 1, 1 - width], dtype=np.int64
    )
    while size > 0:
        if done >= budget:
            status = BUDGET
            break
        # ---- pop the best open node
        if radix:
            if rhead[0] == -1:
                b = 1
                while rhead[b] == -1:
                    b += 1
                n = rhead[b]
                low = rkey[n]
                while n != -1:
                    if rkey[n] < low:
                        low = rkey[n]
                    n = rnext[n]
                last = low
                n = rhead[b]
                rhead[b] = -1
                while n != -1:
                    after = rnext[n]
                    nbk = radix_bucket(rkey[n], last)
                    first = rhead[nbk]
                    rnext[n] = first
                    rprev[n] = -1
                    if first != -1:
                        rprev[first] = n
                    rhead[nbk] = n
                    n = after
            cur = int(rhead[0])
            after = rnext[cur]
            rhead[0] = after
            if after != -1:
                rprev[after] = -1
            size -= 1
        else:
            cur = int(heap_node[0])
            size -= 1
            if size > 0:
                node = heap_node[size]
                fn = heap_f[size]
                hn = heap_h[size]
                i = 0
                while True:
                    child = 2 * i + 1
                    if child >= size:
                        break
                    right = child + 1
                    if right < size and heap_less(
                        heap_f[right], heap_h[right], heap_f[child], heap_h[child]
                    ):
                        child = right
                    if not heap_less(heap_f[child], heap_h[child], fn, hn):
                        break
                    heap_node[i] = heap_node[child]
                    heap_f[i] = heap_f[child]
                    heap_h[i] = heap_h[child]
                    pos[heap_node[i]] = i
                    i = child
                heap_node[i] = node
                heap_f[i] = fn
                heap_h[i] = hn
                pos[node] = i
        state[cur] = (state[cur] & 0xFC) | _CLOSED
        done += 1
        if record:
            order[scalars[_ORDER_LEN]] = cur
            scalars[_ORDER_LEN] += 1
        if cur == goal:
            status = FOUND
            break
        # ---- generate successors: neighbours, or jump points
        cy = cur // width
        cx = cur - cy * width
        gc = g[cur]
        m = moves[cur]
        if jps:
            m &= JPS_PRUNE[state[cur] >> 2]
        for k in range(8):
            if not (m >> k) & 1:
                continue
            if jps:
                # O(1) jump by move k (jps): the next jump point, or the goal or the
                # diagonal's turn towards it when the jump passes them, else nothing.
                dx = MOVE_DX[k]
                dy = MOVE_DY[k]
                v = table[cur, k]
                reach = v if v > 0 else -v
                run = v if v > 0 else 0
                if k < 4:
                    ahead = (gx - cx) * dx if dy == 0 else (gy - cy) * dy
                    if (gy == cy if dy == 0 else gx == cx) and 0 < ahead <= reach:
                        run = ahead
                else:
                    ax = (gx - cx) * dx
                    ay = (gy - cy) * dy
                    if ax > 0 and ay > 0:
                        t_run = ax if ax < ay else ay
                        if t_run <= reach and (v <= 0 or t_run < v):
                            tx = cx + t_run * dx
                            ty = cy + t_run * dy
                            t = ty * width + tx
                            if ty == gy:
                                sv = table[t, 0 if dx > 0 else 2]
                                left = (gx - tx) * dx
                            else:
                                sv = table[t, 1 if dy > 0 else 3]
                                left = (gy - ty) * dy
                            if left <= (sv if sv > 0 else -sv):
                                run = t_run
                if run == 0:
                    continue
                nx = cx + run * dx
                ny = cy + run * dy
                nb_ = ny * width + nx
                step = run * _MOVE_STEP[k] * unit
            else:
                nb_ = cur + offset[k]
                nx = cx + MOVE_DX[k]
                ny = cy + MOVE_DY[k]
                step = _MOVE_STEP[k] * (unit if unit > 0.0 else factor[nb_])
            s = state[nb_] & 3
            if s == _CLOSED:
                continue
            ng = gc + step
            if s == _OPEN and not ng < g[nb_]:
                continue
            g[nb_] = ng
            parent[nb_] = cur
            state[nb_] = _OPEN | (k << 2)
            # ---- open it, or lower its key
            if radix:
                if s == _NEW:
                    size += 1
                else:
                    before = rprev[nb_]
                    after = rnext[nb_]
                    if before == -1:
                        rhead[radix_bucket(rkey[nb_], last)] = after
                    else:
                        rnext[before] = after
                    if after != -1:
                        rprev[after] = before
                key = float_key(ng + heuristic(nx, ny, gx, gy, kind, hweight))
                if key < last:
                    key = last
                rkey[nb_] = key
                nbk = radix_bucket(key, last)
                first = rhead[nbk]
                rnext[nb_] = first
                rprev[nb_] = -1
                if first != -1:
                    rprev[first] = nb_
                rhead[nbk] = nb_
            else:
                if s == _NEW:
                    h = heuristic(nx, ny, gx, gy, kind, hweight)
                    i = size
                    size += 1
                else:
                    i = pos[nb_]
                    h = heap_h[i]
                f = ng + h
                while i > 0:
                    up = (i - 1) >> 1
                    if not heap_less(f, h, heap_f[up], heap_h[up]):
                        break
                    heap_node[i] = heap_node[up]
                    heap_f[i] = heap_f[up]
                    heap_h[i] = heap_h[up]
                    pos[heap_node[i]] = i
                    i = up
                heap_node[i] = nb_
                heap_f[i] = f
                heap_h[i] = h
                pos[nb_] = i
    scalars[_HEAP_SIZE] = size
    scalars[_EXPANSIONS] += done
    scalars[_LAST_KEY] = np.int64(last)
    return status


@nb.njit(cache=True)
def _reconstruct(parent: NDArray[np.int32], goal: int) -> NDArray[np.int64]:
    n = 0
    cur = goal
    while cur != -1:
        n += 1
        cur = parent[cur]
    out = np.empty(n, dtype=np.int64)
    cur = goal
    for i in range(n - 1, -1, -1):
        out[i] = cur
        cur = parent[cur]
    return out


# --------------------------------------------------------------------------------------------
# Python API
# --------------------------------------------------------------------------------------------


class GridSearch:
    """Reusable A* over a traversal-factor array (workspace kept between queries).

    Args:
        factor: (H*W,) float64 from :func:`traversal_factor` (or any array with -1 = blocked
            and factors >= 1 elsewhere).
        width, height: grid size in cells.
    """

    def __init__(self, factor: NDArray[np.float64], *, width: int, height: int) -> None:
        n = width * height
        if factor.shape != (n,):
            raise ValueError(f"factor must have shape ({n},), got {factor.shape}")
        self.factor = np.ascontiguousarray(factor, dtype=np.float64)
        self.width = width
        self.height = height
        count, low, first, equal = _factor_summary(self.factor)
        if count and not low >= 1.0:
            raise ValueError("traversable cells need factors >= 1 (-1 marks a blocked cell)")
        #: The common factor of every traversable cell when they are all equal (then Jump
        #: Point Search applies), else None.
        self.uniform_factor: float | None = float(first) if count and equal else None
        self._jump_table: NDArray[np.int16] | None = None
        self._moves: dict[tuple[int, bool], NDArray[np.uint8]] = {}
        self._state = np.zeros(n, dtype=np.uint8)
        self._g = np.empty(n, dtype=np.float64)
        self._parent = np.empty(n, dtype=np.int32)
        self._scalars = np.zeros(4, dtype=np.int64)
        self._no_order = np.empty(0, dtype=np.int32)
        # The two open lists, allocated on first use (24 and 16 bytes per cell).
        self._binary: tuple[NDArray[np.int32], NDArray[np.float64], NDArray[np.float64],
                            NDArray[np.int32]] | None = None  # fmt: skip
        self._radix: tuple[NDArray[np.uint64], NDArray[np.int32], NDArray[np.int32],
                           NDArray[np.int32]] | None = None  # fmt: skip

    def _open_lists(self, radix: bool) -> _OpenLists:
        """``(heap_node, heap_f, heap_h, pos, key, head, next, prev, bucket)``; the unused
        open list's arrays are empty."""
        n = self.width * self.height
        if radix:
            if self._radix is None:
                self._radix = (
                    np.empty(n, dtype=np.uint64),
                    np.empty(NUM_BUCKETS, dtype=np.int32),
                    np.empty(n, dtype=np.int32),
                    np.empty(n, dtype=np.int32),
                )
            return (*_EMPTY_BINARY, *self._radix)
        if self._binary is None:
            self._binary = (
                np.empty(n, dtype=np.int32),
                np.empty(n, dtype=np.float64),
                np.empty(n, dtype=np.float64),
                np.empty(n, dtype=np.int32),
            )
        return (*self._binary, *_EMPTY_RADIX)

    def moves(self, connectivity: int, corner_cutting: bool) -> NDArray[np.uint8]:
        """The :func:`move_mask` of this grid for these options (computed once, 1 B/cell)."""
        key = (connectivity, corner_cutting)
        if key not in self._moves:
            free = (self.factor >= 0.0).reshape(self.height, self.width)
            self._moves[key] = move_mask(
                free, connectivity=connectivity, corner_cutting=corner_cutting
            )
        return self._moves[key]

    def prepare(
        self, *, connectivity: int = 8, allow_corner_cutting: bool = False, use_jps: bool = True
    ) -> tuple[NDArray[np.uint8], NDArray[np.int16]]:
        """Build what searches with these options precompute (once per grid): the move masks
        and, where Jump Point Search applies, its jump tables. :meth:`search` calls it; call it
        ahead to keep that work out of the first query.

        Returns:
            ``(moves, table)``: the :func:`move_mask` and the (N, 8) jump table, or an empty
            (0, 8) table when plain A* runs.
        """
        moves = self.moves(connectivity, allow_corner_cutting)
        jps = (
            use_jps
            and self.uniform_factor is not None
            and self.width * self.height <= JPS_MAX_CELLS
            and max(self.width, self.height) <= JPS_MAX_SIDE
            and connectivity == 8
            and not allow_corner_cutting
        )
        if not jps:
            return moves, _NO_TABLE
        if self._jump_table is None:
            self._jump_table = jump_tables(self.factor, self.width, self.height)
        return moves, self._jump_table

    def search(
        self,
        start: int,
        goal: int,
        *,
        connectivity: int = 8,
        allow_corner_cutting: bool = False,
        heuristic: Heuristic = "octile",
        weight: float = 1.0,
        max_expansions: int = 0,
        timeout: float = 0.0,
        cancel: Callable[[], bool] | None = None,
        record_expansions: bool = False,
        use_jps: bool = True,
        open_list: OpenList = "auto",
    ) -> tuple[NDArray[np.int64] | None, float, int, NDArray[np.int32] | None]:
        """Search from flat cell ``start`` to flat cell ``goal``.

        With ``use_jps`` (default) and a uniform-cost grid searched 8-connected without
        corner cutting, Jump Point Search runs instead of plain A*: the same optimal costs,
        far fewer expansions (``expansions`` then counts jump points).

        ``open_list`` ``"auto"`` picks the radix heap (:mod:`planner.planning.open_list`)
        whenever the popped f values cannot decrease (weight <= 1 with a consistent heuristic:
        octile or euclidean, manhattan only 4-connected) and the binary heap otherwise; ``"radix"``
        insists on it (ValueError when it does not apply), ``"binary"`` forces the binary
        heap. Both return optimal costs; ties between equal f may break differently.

        Returns:
            ``(cells, cost, expansions, order)``: flat cell indices of the path (None if the
            goal is unreachable), its cost in cells, the expansion count and the expansion
            order (None unless recorded).

        Raises:
            PlannerTimedOut: the expansion or time limit was hit.
            PlannerCancelled: ``cancel()`` returned True.
            ValueError: cells outside the grid, an unknown heuristic or open list, a weight
                that is not a positive number, or ``open_list="radix"`` with a weight > 1 or
                an inconsistent heuristic.
        """
        n = self.width * self.height
        if not (0 <= start < n and 0 <= goal < n):
            raise ValueError(f"start {start} and goal {goal} must be cell indices in 0..{n - 1}")
        if heuristic not in _HEURISTICS:
            raise ValueError(f"heuristic must be one of {sorted(_HEURISTICS)}, got {heuristic!r}")
        if not (math.isfinite(weight) and weight > 0):
            raise ValueError(f"weight must be a finite number > 0, got {weight!r}")
        kind = _HEURISTICS[heuristic]
        monotone = weight <= 1.0 and (heuristic != "manhattan" or connectivity == 4)
        if open_list == "radix" and not monotone:
            raise ValueError(
                "the radix heap needs f values that never decrease: weight <= 1 and a "
                f"consistent heuristic (got weight={weight}, {heuristic}, "
                f"{connectivity}-connected)"
            )
        if open_list not in ("auto", "radix", "binary"):
            raise ValueError(f"open_list must be 'auto', 'radix' or 'binary', got {open_list!r}")
        radix = monotone and open_list != "binary"
        lists = self._open_lists(radix)
        order = (
            np.empty(self.width * self.height, dtype=np.int32)
            if record_expansions
            else self._no_order
        )
        moves, table = self.prepare(
            connectivity=connectivity, allow_corner_cutting=allow_corner_cutting, use_jps=use_jps
        )
        jps = table is not _NO_TABLE
        unit = float(self.uniform_factor) if self.uniform_factor is not None else 0.0
        hweight = weight * unit if unit > 0.0 else weight
        _search_init(
            start,
            goal,
            self.width,
            kind,
            hweight,
            radix,
            self._state,
            self._g,
            self._parent,
            *lists,
            self._scalars,
        )
        chunked = cancel is not None or timeout > 0
        limit = max_expansions if max_expansions > 0 else 2**62
        chunk = 65536 if chunked else limit
        t0 = time.perf_counter()
        while True:
            budget = min(chunk, limit - int(self._scalars[_EXPANSIONS]))
            status = _search_run(
                self.factor,
                moves,
                table,
                self.width,
                goal,
                jps,
                unit,
                kind,
                hweight,
                budget,
                radix,
                self._state,
                self._g,
                self._parent,
                *lists,
                self._scalars,
                order,
            )
            expansions = int(self._scalars[_EXPANSIONS])
            if status != BUDGET:
                break
            if expansions >= limit:
                raise PlannerTimedOut(f"A* hit max_expansions={max_expansions}")
            if cancel is not None and cancel():
                raise PlannerCancelled(f"A* cancelled after {expansions} expansions")
            if timeout > 0 and time.perf_counter() - t0 > timeout:
                raise PlannerTimedOut(f"A* exceeded its timeout of {timeout:g} s")
        rec = order[: int(self._scalars[_ORDER_LEN])].copy() if record_expansions else None
        if status == EXHAUSTED:
            return None, math.inf, expansions, rec
        cells = _reconstruct(self._parent, goal)
        if jps:
            cells = fill_jumps(cells, self.width)
        return cells, float(self._g[goal]), expansions, rec
