"""Pure numpy layers: what the studio draws, computed without a server (tested headless).

Conventions follow ``planner.world.grid``: arrays are ``data[iy, ix]`` with row 0 at the map origin
(the bottom of the map). viser's ``add_image`` puts pixel row 0 at -y/2 of the image plane,
i.e. at the bottom when seen from above, so these images go in unflipped.

Colours (RGB, also listed in :data:`LEGEND` for the markdown legend):

* map: free white, occupied near-black, unknown grey, ``scale`` values in between;
* costmap overlay (translucent): lethal dark purple, inscribed red, decaying cost blue ->
  orange with rising opacity, unknown blue-grey;
* path blue, trajectory green, forces: attractive cyan, repulsive magenta, total black
  (the goal gizmo owns red/green/blue).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.control.apf import FieldState, beam_weights, field_forces
from planner.types import LaserScan, Pose2D
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION

Rgb = tuple[int, int, int]

# ---------------------------------------------------------------------------------- colours

FREE_RGB: Rgb = (250, 250, 248)
OCCUPIED_RGB: Rgb = (34, 34, 40)
UNKNOWN_RGB: Rgb = (168, 170, 178)

LETHAL_RGBA = (60, 20, 90, 110)
INSCRIBED_RGBA = (225, 35, 55, 150)
DECAY_LOW_RGB: Rgb = (70, 140, 235)
DECAY_HIGH_RGB: Rgb = (255, 150, 20)
DECAY_ALPHA = (40, 150)  # alpha at cost 1 and at cost 252
UNKNOWN_RGBA = (90, 110, 150, 110)

EXPANDED_EARLY_RGB: Rgb = (255, 235, 120)
EXPANDED_LATE_RGB: Rgb = (230, 90, 200)
EXPANDED_ALPHA = 120

PATH_RGB: Rgb = (25, 100, 255)
PREVIEW_RGB: Rgb = (120, 170, 255)
TRAJECTORY_RGB: Rgb = (0, 160, 80)
GHOST_RGB: Rgb = (130, 130, 140)
LOOKAHEAD_RGB: Rgb = (255, 120, 0)
LASER_HIT_RGB: Rgb = (255, 40, 40)
LASER_BEAM_RGB: Rgb = (255, 150, 150)
ATTRACTIVE_RGB: Rgb = (0, 185, 205)
REPULSIVE_RGB: Rgb = (235, 0, 150)
TOTAL_RGB: Rgb = (20, 20, 20)
FIELD_RGB: Rgb = (95, 45, 160)
START_RGB: Rgb = (40, 180, 70)
GOAL_RGB: Rgb = (220, 30, 30)
OBSTACLE_RGB: Rgb = (255, 140, 0)
#: the world's static obstacles the robot's map lacks (unmapped, a closed door)
WORLD_EXTRA_RGB: Rgb = (0, 170, 170)
#: cells the obstacle layer has marked from the laser
OBSERVED_RGB: Rgb = (140, 40, 200)
FOOTPRINT_RGB: Rgb = (20, 60, 140)

#: (label, rgb, alpha 0..1) rows of the legend, in display order.
LEGEND: tuple[tuple[str, Rgb, float], ...] = (
    ("free", FREE_RGB, 1.0),
    ("wall (occupied)", OCCUPIED_RGB, 1.0),
    ("unknown", UNKNOWN_RGB, 1.0),
    ("costmap: lethal", LETHAL_RGBA[:3], LETHAL_RGBA[3] / 255),
    ("costmap: inscribed (robot centre may not enter)", INSCRIBED_RGBA[:3], 0.6),
    ("costmap: inflated cost, low", DECAY_LOW_RGB, 0.35),
    ("costmap: inflated cost, high", DECAY_HIGH_RGB, 0.6),
    ("costmap: unknown", UNKNOWN_RGBA[:3], 0.5),
    ("A* expanded cells (early to late)", EXPANDED_LATE_RGB, 0.5),
    ("A* path", PATH_RGB, 1.0),
    ("driven trajectory", TRAJECTORY_RGB, 1.0),
    ("pure-APF ghost", GHOST_RGB, 0.6),
    ("lookahead point", LOOKAHEAD_RGB, 1.0),
    ("laser hits / beams", LASER_HIT_RGB, 1.0),
    ("force: attractive", ATTRACTIVE_RGB, 1.0),
    ("force: repulsive", REPULSIVE_RGB, 1.0),
    ("force: total (clipped)", TOTAL_RGB, 1.0),
    ("force field (total)", FIELD_RGB, 1.0),
    ("start", START_RGB, 1.0),
    ("goal and goal tolerance", GOAL_RGB, 1.0),
    ("dynamic obstacle", OBSTACLE_RGB, 1.0),
    ("world only: obstacle not on the robot's map", WORLD_EXTRA_RGB, 0.75),
    ("obstacle layer: marked by the laser", OBSERVED_RGB, 0.8),
)


def mask_rgba(mask: ArrayLike, rgb: Rgb, alpha: float) -> NDArray[np.uint8]:
    """(H, W) bool -> (H, W, 4) uint8 overlay: ``rgb`` at ``alpha`` where True, transparent
    elsewhere."""
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {m.shape}")
    out = np.zeros((*m.shape, 4), dtype=np.uint8)
    out[m] = (*rgb, int(round(255 * alpha)))
    return out


# ---------------------------------------------------------------------------------- images


def upsample_factor(
    height: int, width: int, *, max_texture: int = 2048, max_factor: int = 8
) -> int:
    """Integer upsampling so cells stay crisp under linear texture filtering, with the texture's
    longest side capped at ``max_texture`` pixels (never below 1)."""
    longest = max(int(height), int(width), 1)
    return int(max(1, min(max_factor, max_texture // longest)))


def upsample(img: NDArray[np.uint8], k: int) -> NDArray[np.uint8]:
    """Each pixel becomes a ``k x k`` block (same result as ``np.kron(img, ones((k, k, 1)))``)."""
    if k <= 1:
        return np.ascontiguousarray(img)
    return np.ascontiguousarray(np.repeat(np.repeat(img, k, axis=0), k, axis=1))


def _occupancy_formula(data: ArrayLike) -> NDArray[np.uint8]:
    """The colour rule of :func:`occupancy_rgb` (evaluated once per value for its table)."""
    occ = np.asarray(data)
    if occ.ndim != 2:
        raise ValueError(f"occupancy data must be 2-D, got shape {occ.shape}")
    p = np.clip(occ.astype(np.float64), 0.0, 100.0)[..., None] / 100.0
    free = np.asarray(FREE_RGB, dtype=np.float64)
    occd = np.asarray(OCCUPIED_RGB, dtype=np.float64)
    rgb = free * (1.0 - p) + occd * p
    rgb[occ < 0] = UNKNOWN_RGB
    return np.rint(rgb).astype(np.uint8)


def _costmap_formula(cost: ArrayLike) -> NDArray[np.uint8]:
    """The colour rule of :func:`costmap_rgba` (evaluated once per value for its table)."""
    c = np.asarray(cost)
    if c.ndim != 2:
        raise ValueError(f"cost must be 2-D, got shape {c.shape}")
    c = c.astype(np.int64)
    out = np.zeros(c.shape + (4,), dtype=np.uint8)
    decay = (c > 0) & (c < INSCRIBED_INFLATED_OBSTACLE)
    if np.any(decay):
        f = (c[decay].astype(np.float64) - 1.0) / 251.0
        lo = np.asarray(DECAY_LOW_RGB, dtype=np.float64)
        hi = np.asarray(DECAY_HIGH_RGB, dtype=np.float64)
        rgb = lo[None, :] * (1.0 - f[:, None]) + hi[None, :] * f[:, None]
        a = DECAY_ALPHA[0] + (DECAY_ALPHA[1] - DECAY_ALPHA[0]) * f
        out[decay, :3] = np.rint(rgb).astype(np.uint8)
        out[decay, 3] = np.rint(a).astype(np.uint8)
    out[c == INSCRIBED_INFLATED_OBSTACLE] = INSCRIBED_RGBA
    out[c == LETHAL_OBSTACLE] = LETHAL_RGBA
    out[c == NO_INFORMATION] = UNKNOWN_RGBA
    return out


_OCC_LUT = _occupancy_formula(np.arange(-1, 101, dtype=np.int16)[None, :])[0]  # (102, 3)
_COST_LUT = _costmap_formula(np.arange(256, dtype=np.uint8)[None, :])[0]  # (256, 4)


def occupancy_rgb(data: ArrayLike) -> NDArray[np.uint8]:
    """Occupancy grid (H, W) int (0..100, -1 unknown) -> (H, W, 3) uint8, row 0 = map origin
    (a table lookup: a 2000 x 2000 map in milliseconds)."""
    occ = np.asarray(data)
    if occ.ndim != 2:
        raise ValueError(f"occupancy data must be 2-D, got shape {occ.shape}")
    idx = np.clip(occ, -1, 100).astype(np.intp) + 1
    return _OCC_LUT[idx]


def costmap_rgba(cost: ArrayLike) -> NDArray[np.uint8]:
    """Costmap (H, W) uint8 (0 free .. 252 decaying, 253 inscribed, 254 lethal, 255 unknown)
    -> translucent (H, W, 4) uint8 overlay; free cells are fully transparent (a table
    lookup)."""
    c = np.asarray(cost)
    if c.ndim != 2:
        raise ValueError(f"cost must be 2-D, got shape {c.shape}")
    return _COST_LUT[np.clip(c, 0, 255).astype(np.intp)]


def expansions_rgba(expanded: ArrayLike | None, shape: tuple[int, int]) -> NDArray[np.uint8]:
    """A* expanded cells ``(K, 2)`` as ``(ix, iy)`` in expansion order -> (H, W, 4) overlay,
    coloured from early (yellow) to late (magenta)."""
    h, w = shape
    out = np.zeros((h, w, 4), dtype=np.uint8)
    if expanded is None:
        return out
    cells = np.asarray(expanded, dtype=np.int64).reshape(-1, 2)
    if cells.shape[0] == 0:
        return out
    ix, iy = cells[:, 0], cells[:, 1]
    ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    ix, iy = ix[ok], iy[ok]
    n = ix.shape[0]
    f = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(n)
    lo = np.asarray(EXPANDED_EARLY_RGB, dtype=np.float64)
    hi = np.asarray(EXPANDED_LATE_RGB, dtype=np.float64)
    rgb = lo[None, :] * (1.0 - f[:, None]) + hi[None, :] * f[:, None]
    out[iy, ix, :3] = np.rint(rgb).astype(np.uint8)
    out[iy, ix, 3] = EXPANDED_ALPHA
    return out


# ---------------------------------------------------------------------------------- geometry


def map_extent(
    width: int, height: int, resolution: float, origin_x: float, origin_y: float
) -> tuple[float, float, float, float]:
    """``(center_x, center_y, width_m, height_m)`` of a grid."""
    wm, hm = width * resolution, height * resolution
    return origin_x + 0.5 * wm, origin_y + 0.5 * hm, wm, hm


def polyline_segments(points: ArrayLike, z: float = 0.0) -> NDArray[np.float32]:
    """(N, 2) polyline -> (N-1, 2, 3) float32 segments at height ``z`` (empty for N < 2)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] < 2:
        return np.zeros((0, 2, 3), dtype=np.float32)
    p3 = np.concatenate([p, np.full((p.shape[0], 1), z)], axis=1)
    return np.stack([p3[:-1], p3[1:]], axis=1).astype(np.float32)


def decimate_polyline(points: ArrayLike, max_points: int) -> NDArray[np.float64]:
    """Keep at most ``max_points`` points of a polyline (always the first and the last)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = p.shape[0]
    if n <= max_points or max_points < 2:
        return p
    idx = np.unique(np.linspace(0, n - 1, max_points).round().astype(np.int64))
    return p[idx]


def circle_segments(
    center: ArrayLike, radius: float, z: float = 0.0, n: int = 48
) -> NDArray[np.float32]:
    """A circle as ``n`` line segments (n, 2, 3)."""
    c = np.asarray(center, dtype=np.float64).reshape(2)
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    pts = np.stack([c[0] + radius * np.cos(a), c[1] + radius * np.sin(a)], axis=1)
    return polyline_segments(pts, z)


def polygon_segments(poly: ArrayLike, z: float = 0.0) -> NDArray[np.float32]:
    """A closed polygon (N, 2) as N line segments (N, 2, 3)."""
    p = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
    return polyline_segments(np.vstack([p, p[:1]]), z)


def _ear_clip(poly: NDArray[np.float64]) -> NDArray[np.uint32]:
    """Triangles (N-2, 3) of a simple counter-clockwise polygon (N, 2), by ear clipping."""
    idx = list(range(poly.shape[0]))
    tris: list[tuple[int, int, int]] = []

    def cross(o: int, a: int, b: int) -> float:
        return float(
            (poly[a, 0] - poly[o, 0]) * (poly[b, 1] - poly[o, 1])
            - (poly[a, 1] - poly[o, 1]) * (poly[b, 0] - poly[o, 0])
        )

    guard = 0
    while len(idx) > 3 and guard < 10_000:
        guard += 1
        for k in range(len(idx)):
            i, j, m = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if cross(i, j, m) <= 0.0:
                continue  # reflex (or flat) corner: not an ear
            if any(
                cross(i, j, q) >= 0.0 and cross(j, m, q) >= 0.0 and cross(m, i, q) >= 0.0
                for q in idx
                if q not in (i, j, m)
            ):
                continue  # another vertex inside the triangle
            tris.append((i, j, m))
            del idx[k]
            break
        else:  # numerically degenerate: fan the rest
            break
    tris.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
    return np.asarray(tris, dtype=np.uint32)


def prism_mesh(poly: ArrayLike, height: float) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A counter-clockwise simple polygon (N, 2) extruded from z = 0 to ``height``:
    vertices (2N, 3) and outward triangles (4N - 4, 3), for the robot's body."""
    p = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
    n = p.shape[0]
    verts = np.zeros((2 * n, 3), dtype=np.float32)
    verts[:n, :2] = p
    verts[n:, :2] = p
    verts[n:, 2] = height
    cap = _ear_clip(p)
    faces = [cap[:, ::-1], cap + n]  # bottom faces down, top faces up
    side = []
    for i in range(n):
        j = (i + 1) % n
        side += [(i, j, j + n), (i, j + n, i + n)]
    faces.append(np.asarray(side, dtype=np.uint32))
    return verts, np.ascontiguousarray(np.vstack(faces), dtype=np.uint32)


def yaw_wxyz(theta: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``theta`` about +z."""
    return (math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta))


def scan_layers(
    pose: Pose2D, scan: LaserScan | None, z: float = 0.0
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Laser hits (M, 3) and beams (M, 2, 3) from the sensor to each valid hit (world frame)."""
    if scan is None or len(scan) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 2, 3), np.float32)
    hits = np.asarray(scan.points_world(pose), dtype=np.float64).reshape(-1, 2)
    h3 = np.concatenate([hits, np.full((hits.shape[0], 1), z)], axis=1)
    origin = np.array([pose.x, pose.y, z])
    beams = np.stack([np.broadcast_to(origin, h3.shape), h3], axis=1)
    return h3.astype(np.float32), beams.astype(np.float32)


def arrow_length(norm: ArrayLike, *, max_length: float, reference: float) -> NDArray[np.float64]:
    """Readable arrow length for force norms: ``max_length * tanh(norm / reference)`` (small
    forces stay visible, large ones stay bounded)."""
    n = np.asarray(norm, dtype=np.float64)
    return np.asarray(max_length * np.tanh(n / max(reference, 1e-12)))


def vectors_to_arrows(
    origins: ArrayLike,
    vectors: ArrayLike,
    z: float = 0.0,
    *,
    max_length: float = 0.6,
    reference: float = 1.5,
) -> NDArray[np.float32]:
    """Vectors (Q, 2) at points (Q, 2) -> arrow segments (Q, 2, 3), lengths by
    :func:`arrow_length`. Zero vectors become zero-length arrows."""
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    n = np.hypot(v[:, 0], v[:, 1])
    length = arrow_length(n, max_length=max_length, reference=reference)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(n[:, None] > 1e-12, v / np.maximum(n, 1e-12)[:, None], 0.0)
    tips = o + unit * length[:, None]
    zz = np.full((o.shape[0], 1), z)
    return np.stack(
        [np.concatenate([o, zz], axis=1), np.concatenate([tips, zz], axis=1)], axis=1
    ).astype(np.float32)


def force_arrows(
    xy: ArrayLike,
    attractive: ArrayLike,
    repulsive: ArrayLike,
    total: ArrayLike,
    z: float = 0.0,
    *,
    max_length: float = 0.8,
    reference: float = 1.0,
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """The three force vectors at the robot -> arrows (3, 2, 3) and colours (3, 3):
    attractive, repulsive, total."""
    o = np.tile(np.asarray(xy, dtype=np.float64).reshape(1, 2), (3, 1))
    vec = np.stack(
        [np.asarray(f, dtype=np.float64).reshape(2) for f in (attractive, repulsive, total)]
    )
    pts = vectors_to_arrows(o, vec, z, max_length=max_length, reference=reference)
    colours = np.array([ATTRACTIVE_RGB, REPULSIVE_RGB, TOTAL_RGB], dtype=np.uint8)
    return pts, colours


def field_grid(center: ArrayLike, *, half_size: float = 1.5, n: int = 15) -> NDArray[np.float64]:
    """``n x n`` sample points (n*n, 2) on a square of half-width ``half_size`` around
    ``center``."""
    c = np.asarray(center, dtype=np.float64).reshape(2)
    s = np.linspace(-half_size, half_size, n)
    gx, gy = np.meshgrid(c[0] + s, c[1] + s)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def force_field(
    points: ArrayLike,
    *,
    field: FieldState,
    target: ArrayLike,
    obstacles: ArrayLike,
    angle_increment: float,
) -> NDArray[np.float64]:
    """Total APF force (Q, 2) at sample points (Q, 2), m, for the field the controller applied
    (``Command.field`` / ``Snapshot.field``: effective rho0, escape boost and damping), its
    target (the lookahead point, (2,)) and the laser points it saw (M, 2, world), spaced
    ``angle_increment`` rad apart. At the control pose this is the applied force exactly
    (:func:`planner.control.apf.field_forces`)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    obs = np.ascontiguousarray(np.asarray(obstacles, dtype=np.float64).reshape(-1, 2))
    weights = beam_weights(angle_increment, obs.shape[0])
    tgt = np.asarray(target, dtype=np.float64).reshape(2)
    f = field_forces(pts, tgt, obs, weights, field)
    return np.asarray(f.total, dtype=np.float64).reshape(-1, 2)


def ray_ground_intersection(
    origin: Sequence[float], direction: Sequence[float]
) -> tuple[float, float] | None:
    """Where a click ray meets the ground plane z = 0, or None if it points away from it."""
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or abs(d[2]) < 1e-9:
        return None
    s = -o[2] / d[2]
    if s < 0:
        return None
    p = o + s * d
    return float(p[0]), float(p[1])


def downsample_series(
    columns: Sequence[ArrayLike], max_points: int
) -> tuple[NDArray[np.float64], ...]:
    """Thin equally long 1-D arrays to at most ``max_points`` samples (first and last kept);
    non-finite values become 0 (uPlot needs finite numbers)."""
    cols = [np.asarray(c, dtype=np.float64).ravel() for c in columns]
    n = cols[0].shape[0] if cols else 0
    if n > max_points >= 2:
        idx = np.unique(np.linspace(0, n - 1, max_points).round().astype(np.int64))
        cols = [c[idx] for c in cols]
    return tuple(np.nan_to_num(c, nan=0.0, posinf=0.0, neginf=0.0) for c in cols)


def legend_markdown() -> str:
    """A markdown legend with colour swatches (static, trusted HTML)."""
    rows = []
    for label, (r, g, b), a in LEGEND:
        sw = (
            f'<span style="display:inline-block;width:0.9em;height:0.9em;'
            f"background:rgba({r},{g},{b},{a:.2f});border:1px solid #888;"
            f'vertical-align:middle;margin-right:0.4em"></span>'
        )
        rows.append(f"{sw}{label}<br/>")
    return "\n".join(rows)
