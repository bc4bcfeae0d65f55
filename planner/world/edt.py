"""Exact Euclidean distance transform (Felzenszwalb & Huttenlocher, 2012), compiled.

"Distance Transforms of Sampled Functions", Theory of Computing 8:415-428. Two separable
passes of the 1-D lower envelope of parabolas give the exact squared Euclidean distance from
every cell centre to the nearest feature cell centre. Same values as
``scipy.ndimage.distance_transform_edt(~feature)`` (a test checks it), several times faster
and parallel over rows and columns, so a 4000 x 4000 map inflates in a fraction of a second.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb

_INF = 1e20


@nb.njit(cache=True, inline="always")
def _dt_1d(
    f: NDArray[np.float64],
    n: int,
    d: NDArray[np.float64],
    v: NDArray[np.int64],
    z: NDArray[np.float64],
) -> None:
    # Lower envelope of parabolas y = (q - p)^2 + f[p]; result into d[0:n].
    k = 0
    v[0] = 0
    z[0] = -_INF
    z[1] = _INF
    for q in range(1, n):
        if f[q] >= _INF:
            continue
        while True:
            p = v[k]
            if f[p] >= _INF:
                # Empty envelope so far: replace the placeholder.
                v[k] = q
                z[k] = -_INF
                z[k + 1] = _INF
                break
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * q - 2.0 * p)
            if s <= z[k]:
                if k == 0:
                    v[0] = q
                    z[0] = -_INF
                    z[1] = _INF
                    break
                k -= 1
                continue
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = _INF
            break
    if f[v[0]] >= _INF:
        for q in range(n):
            d[q] = _INF
        return
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        p = v[k]
        d[q] = (q - p) * (q - p) + f[p]


def _edt_py(feature: NDArray[np.bool_], scale: float) -> NDArray[np.float64]:
    h, w = feature.shape
    big = h + w + 1
    # Pass 1: distance to the nearest feature in the same column, by two sweeps over rows so
    # that memory is read contiguously.
    col = np.empty((h, w), dtype=np.float64)
    block = 256
    nblocks = (w + block - 1) // block
    for b in nb.prange(nblocks):
        x0 = b * block
        x1 = min(w, x0 + block)
        prev = np.full(x1 - x0, big, dtype=np.int64)
        for y in range(h):
            for x in range(x0, x1):
                if feature[y, x]:
                    prev[x - x0] = 0
                elif prev[x - x0] < big:
                    prev[x - x0] += 1
                col[y, x] = prev[x - x0]
        prev[:] = big
        for y in range(h - 1, -1, -1):
            for x in range(x0, x1):
                if feature[y, x]:
                    prev[x - x0] = 0
                elif prev[x - x0] < big:
                    prev[x - x0] += 1
                c = col[y, x]
                if prev[x - x0] < c:
                    c = prev[x - x0]
                col[y, x] = c * c if c < big else _INF
    # Pass 2: exact 1-D transform along each row (lower envelope of parabolas).
    out = np.empty((h, w), dtype=np.float64)
    for y in nb.prange(h):
        d = np.empty(w, dtype=np.float64)
        v = np.empty(w, dtype=np.int64)
        z = np.empty(w + 1, dtype=np.float64)
        _dt_1d(col[y], w, d, v, z)
        for x in range(w):
            out[y, x] = np.sqrt(d[x]) * scale if d[x] < _INF else np.inf
    return out


# Two compilations of the same kernel: the serial one avoids the ~0.5 s start-up of numba's
# parallel runtime on the small maps the CLI and the studio open first.
_edt_serial = nb.njit(cache=True)(_edt_py)
_edt_parallel = nb.njit(cache=True, parallel=True)(_edt_py)

#: Maps with more cells than this use the parallel kernel.
PARALLEL_MIN_CELLS = 1_000_000


def distance_to_features(
    feature: NDArray[np.bool_], *, resolution: float = 1.0
) -> NDArray[np.float64]:
    """Exact Euclidean distance from each cell centre to the nearest feature cell centre.

    Args:
        feature: (H, W) bool, True at feature (e.g. lethal) cells.
        resolution: metres per cell; the result is scaled by it.

    Returns:
        (H, W) float64 distances in metres (0 on features, ``inf`` everywhere if there is
        no feature at all).
    """
    feat = np.ascontiguousarray(feature, dtype=np.bool_)
    if feat.ndim != 2:
        raise ValueError(f"feature must be 2-D, got shape {feat.shape}")
    if not feat.any():
        return np.full(feat.shape, np.inf)
    kernel = _edt_parallel if feat.size >= PARALLEL_MIN_CELLS else _edt_serial
    out: NDArray[np.float64] = kernel(feat, float(resolution))
    return out
