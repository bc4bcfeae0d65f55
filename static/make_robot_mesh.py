"""Write ``static/robot.glb``: the studio's robot model (deterministic, trimesh only).

The model has a unit footprint radius (the studio scales it by ``apf_local.robot_radius``) and
faces +x: a dark blue cylindrical body, a blue top plate and an amber wedge pointing forward
so the heading reads from above.

Usage::

    python static/make_robot_mesh.py            # (re)write static/robot.glb
    python static/make_robot_mesh.py --check    # exit 1 if the file is out of date
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent / "robot.glb"

BODY = (25, 70, 150, 255)
PLATE = (40, 105, 200, 255)
WEDGE = (255, 190, 0, 255)


def _coloured(mesh: trimesh.Trimesh, rgba: tuple[int, int, int, int]) -> trimesh.Trimesh:
    colours = np.tile(np.array(rgba, dtype=np.uint8), (len(mesh.faces), 1))
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=colours)
    return mesh


def _cylinder(
    radius: float, z0: float, z1: float, rgba: tuple[int, int, int, int]
) -> trimesh.Trimesh:
    cyl = trimesh.creation.cylinder(radius=radius, height=z1 - z0, sections=48)
    cyl.apply_translation([0.0, 0.0, 0.5 * (z0 + z1)])
    return _coloured(cyl, rgba)


def _prism(xy: list[tuple[float, float]], z0: float, z1: float) -> trimesh.Trimesh:
    """A triangular prism over the counter-clockwise triangle ``xy``."""
    (ax, ay), (bx, by), (cx, cy) = xy
    v = np.array(
        [[ax, ay, z0], [bx, by, z0], [cx, cy, z0], [ax, ay, z1], [bx, by, z1], [cx, cy, z1]],
        dtype=np.float64,
    )
    f = np.array(
        [
            [0, 2, 1],  # bottom (facing down)
            [3, 4, 5],  # top
            [0, 1, 4],
            [0, 4, 3],
            [1, 2, 5],
            [1, 5, 4],
            [2, 0, 3],
            [2, 3, 5],
        ],
        dtype=np.int64,
    )
    return trimesh.Trimesh(vertices=v, faces=f, process=False)


def build_robot_mesh() -> trimesh.Trimesh:
    body = _cylinder(1.0, 0.0, 0.8, BODY)
    plate = _cylinder(0.9, 0.8, 0.88, PLATE)
    wedge = _coloured(_prism([(0.85, 0.0), (-0.45, 0.55), (-0.45, -0.55)], 0.88, 1.02), WEDGE)
    return trimesh.util.concatenate([body, plate, wedge])


def glb_bytes() -> bytes:
    data = build_robot_mesh().export(file_type="glb")
    assert isinstance(data, bytes)
    return data


def main(argv: list[str]) -> int:
    data = glb_bytes()
    if "--check" in argv:
        if not OUT.is_file() or OUT.read_bytes() != data:
            print(f"{OUT} is out of date; run python static/make_robot_mesh.py")
            return 1
        print(f"{OUT} is up to date")
        return 0
    OUT.write_bytes(data)
    print(f"wrote {OUT} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
