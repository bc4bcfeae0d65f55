"""The open list shared by the A* and JPS kernels: an indexed binary heap with decrease-key.

Entries are ordered by ``f`` and, on equal ``f``, by smaller ``h`` (nodes nearer the goal
first), so equal inputs always expand in the same order. ``pos[node]`` is the node's heap slot.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray


@nb.njit(cache=True, inline="always")
def _less(fa: float, ha: float, fb: float, hb: float) -> bool:
    return fa < fb or (fa == fb and ha < hb)


@nb.njit(cache=True)
def sift_up(
    i: int,
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
) -> None:
    node = heap_node[i]
    f = heap_f[i]
    h = heap_h[i]
    while i > 0:
        up = (i - 1) >> 1
        if _less(f, h, heap_f[up], heap_h[up]):
            heap_node[i] = heap_node[up]
            heap_f[i] = heap_f[up]
            heap_h[i] = heap_h[up]
            pos[heap_node[i]] = i
            i = up
        else:
            break
    heap_node[i] = node
    heap_f[i] = f
    heap_h[i] = h
    pos[node] = i


@nb.njit(cache=True)
def sift_down(
    i: int,
    size: int,
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
) -> None:
    node = heap_node[i]
    f = heap_f[i]
    h = heap_h[i]
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        right = child + 1
        if right < size and _less(heap_f[right], heap_h[right], heap_f[child], heap_h[child]):
            child = right
        if _less(heap_f[child], heap_h[child], f, h):
            heap_node[i] = heap_node[child]
            heap_f[i] = heap_f[child]
            heap_h[i] = heap_h[child]
            pos[heap_node[i]] = i
            i = child
        else:
            break
    heap_node[i] = node
    heap_f[i] = f
    heap_h[i] = h
    pos[node] = i


@nb.njit(cache=True)
def heap_pop(
    size: int,
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
) -> tuple[int, int]:
    """Remove the minimum; returns ``(node, new_size)``."""
    top = int(heap_node[0])
    size -= 1
    if size > 0:
        heap_node[0] = heap_node[size]
        heap_f[0] = heap_f[size]
        heap_h[0] = heap_h[size]
        sift_down(0, size, heap_node, heap_f, heap_h, pos)
    return top, size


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
def heap_push_or_decrease(
    node: int,
    x: int,
    y: int,
    ng: float,
    cur: int,
    gx: int,
    gy: int,
    kind: int,
    weight: float,
    state: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    heap_node: NDArray[np.int32],
    heap_f: NDArray[np.float64],
    heap_h: NDArray[np.float64],
    pos: NDArray[np.int32],
    size: int,
) -> int:
    """Open ``node`` with cost ``ng`` via ``cur``, or lower its cost; returns the heap size."""
    s = state[node]
    if s == 0:
        g[node] = ng
        parent[node] = cur
        h = heuristic(x, y, gx, gy, kind, weight)
        state[node] = 1
        heap_node[size] = node
        heap_f[size] = ng + h
        heap_h[size] = h
        sift_up(size, heap_node, heap_f, heap_h, pos)
        return size + 1
    if s == 1 and ng < g[node]:
        g[node] = ng
        parent[node] = cur
        i = pos[node]
        heap_f[i] = ng + heap_h[i]
        sift_up(i, heap_node, heap_f, heap_h, pos)
    return size
