"""The two open lists of the A* kernel, and the scalar helpers the kernel inlines.

**Binary heap** (any heuristic, any weight). An indexed binary heap with decrease-key:
``heap_node``/``heap_f``/``heap_h`` hold the entries, ``pos[node]`` a node's slot. Entries are
ordered by f and, on equal f, by smaller h (nodes nearer the goal first).

**Radix heap** (weight <= 1 with a consistent heuristic). Ahuja, Mehlhorn, Orlin & Tarjan,
"Faster Algorithms for the Shortest Path Problem" (J. ACM 37(2), 1990), sec. 2 (the one-level
radix heap), on 64-bit keys. With a consistent heuristic the f values A* pops never decrease,
which is all a radix heap needs: O(1) insertion and decrease-key and a few bucket moves per
pop, instead of a binary heap's O(log n) sift with an unpredictable branch per level.

* Keys are the IEEE-754 bit patterns of the non-negative float64 f values (:func:`float_key`):
  read as unsigned integers they order exactly like the values, so nothing is quantised.
* Bucket ``b`` holds the nodes whose key first differs from the last popped key ``last`` at bit
  ``b - 1``; bucket 0 holds key == last (:func:`radix_bucket`). Popping from an empty bucket 0
  finds the minimum of the lowest non-empty bucket, makes it ``last`` and redistributes that
  bucket into lower ones.
* A key that rounding left an ulp below ``last`` (``g + c + h'`` versus ``g + h`` in floating
  point, equal in exact arithmetic) is raised to ``last``.
* Buckets are intrusive doubly linked lists threaded through per-node arrays (``key``,
  ``rnext``, ``rprev``, ``rbucket``, and ``rhead`` (65,) for the first node of each bucket), so
  a node is in the heap at most once and decrease-key is an unlink plus a link. Equal f pops
  last in, first out: the node generated most recently (the deepest) expands first, a good
  tie-break on grids where many nodes share the optimal f.

The kernel (:func:`planner.planning.grid_search._search_run`) writes both open lists' operations out
inline:
a numba call that takes arrays pays reference counting on every array argument (about 60-80 ns
per call with eight arrays here), more than a whole expansion costs otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import planner.kernels as nb

#: Buckets of a radix heap over 64-bit keys: "equal to last", then one per bit.
NUM_BUCKETS = 65

# numba extensions the kernels below use, defined when numba loads (planner.kernels)
_float_bits: Any = None
leading_zeros: Any = None


def _numba_extensions() -> dict[str, Any]:
    from llvmlite import ir
    from numba.core import types
    from numba.cpython.unsafe.numbers import leading_zeros
    from numba.extending import intrinsic

    @intrinsic
    def _float_bits(typingctx, x):
        """The bit pattern of a float64 as a uint64 (a register bitcast)."""
        sig = types.uint64(types.float64)

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.IntType(64))

        return sig, codegen

    return {"_float_bits": _float_bits, "leading_zeros": leading_zeros}


nb.numba_globals(globals(), _numba_extensions)


@nb.njit(cache=True, inline="always")
def float_key(f: float) -> np.uint64:
    """The radix-heap key of a non-negative f value (orders exactly like ``f``)."""
    return _float_bits(f)


@nb.njit(cache=True, inline="always")
def radix_bucket(key: np.uint64, last: np.uint64) -> int:
    """The bucket of ``key >= last``: 0 if equal, else 1 + the highest bit where they differ."""
    if key == last:
        return 0
    return 64 - int(leading_zeros(key ^ last))


@nb.njit(cache=True, inline="always")
def heap_less(fa: float, ha: float, fb: float, hb: float) -> bool:
    """Binary-heap order: smaller f first, then smaller h."""
    return fa < fb or (fa == fb and ha < hb)
