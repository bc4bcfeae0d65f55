"""studio.layers: pure numpy layers (no server)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.config.params import Params, with_values
from planner.control.apf import FieldState
from planner.control.controller import ApfController
from planner.sim.scenario import load_scenario
from planner.types import LaserScan, Pose2D
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION
from studio import layers as L

SCENARIOS = Path(__file__).resolve().parents[2] / "maps" / "scenarios"


def test_upsample_equals_kron_and_keeps_cells_crisp() -> None:
    img = np.arange(2 * 3 * 4, dtype=np.uint8).reshape(2, 3, 4)
    for k in (1, 2, 5):
        up = L.upsample(img, k)
        assert up.shape == (2 * k, 3 * k, 4)
        assert up.dtype == np.uint8
        np.testing.assert_array_equal(up, np.kron(img, np.ones((k, k, 1), dtype=np.uint8)))
    # every k x k block is one colour
    up = L.upsample(img, 4)
    assert np.all(up[0:4, 4:8] == img[0, 1])


def test_upsample_factor_caps_the_texture() -> None:
    assert L.upsample_factor(160, 200) == 8
    assert L.upsample_factor(1000, 1000) == 2
    assert L.upsample_factor(5000, 100) == 1
    assert L.upsample_factor(300, 300, max_texture=2048) * 300 <= 2048
    assert L.upsample_factor(10, 10, max_factor=3) == 3


def test_occupancy_colours_and_row_orientation() -> None:
    data = np.array([[100, 0, -1], [0, 50, 0]], dtype=np.int8)  # row 0 = map origin (bottom)
    rgb = L.occupancy_rgb(data)
    assert rgb.shape == (2, 3, 3) and rgb.dtype == np.uint8
    assert tuple(rgb[0, 0]) == L.OCCUPIED_RGB
    assert tuple(rgb[0, 1]) == L.FREE_RGB
    assert tuple(rgb[0, 2]) == L.UNKNOWN_RGB
    mid = rgb[1, 1].astype(int)
    assert all(L.OCCUPIED_RGB[i] < mid[i] < L.FREE_RGB[i] for i in range(3))
    # unflipped: viser draws pixel row 0 at the bottom, like grid row 0
    np.testing.assert_array_equal(L.occupancy_rgb(data[::-1])[1], rgb[0])
    # walls are dark, free space is light
    assert max(L.OCCUPIED_RGB) < 60 and min(L.FREE_RGB) > 230
    with pytest.raises(ValueError):
        L.occupancy_rgb(np.zeros(3))


def test_costmap_overlay_colours() -> None:
    cost = np.array(
        [[0, 1, 128, 252, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION]],
        dtype=np.uint8,
    )
    rgba = L.costmap_rgba(cost)
    assert rgba.shape == (1, 7, 4) and rgba.dtype == np.uint8
    assert rgba[0, 0, 3] == 0  # free: fully transparent
    assert tuple(rgba[0, 4]) == L.INSCRIBED_RGBA
    assert tuple(rgba[0, 5]) == L.LETHAL_RGBA
    assert tuple(rgba[0, 6]) == L.UNKNOWN_RGBA
    # decaying cost: opacity rises with cost, always translucent
    alphas = rgba[0, 1:4, 3].astype(int)
    assert 0 < alphas[0] < alphas[1] < alphas[2] < 255
    # lethal, inscribed, decaying and unknown are visibly different colours
    classes = [rgba[0, i, :3].astype(int) for i in (3, 4, 5, 6)]
    for i in range(4):
        for j in range(i + 1, 4):
            assert np.abs(classes[i] - classes[j]).sum() > 60
    # every overlay pixel is translucent (the map stays visible underneath)
    assert np.all(rgba[..., 3] < 255)


def test_expansions_overlay() -> None:
    cells = np.array([[0, 0], [1, 0], [2, 1], [9, 9]])  # last one is out of bounds
    rgba = L.expansions_rgba(cells, (2, 3))
    assert rgba.shape == (2, 3, 4)
    assert rgba[0, 0, 3] > 0 and rgba[0, 1, 3] > 0 and rgba[1, 2, 3] > 0
    assert rgba[1, 0, 3] == 0
    assert tuple(rgba[0, 0, :3]) != tuple(rgba[1, 2, :3])  # early vs late
    assert not L.expansions_rgba(None, (2, 3)).any()
    assert not L.expansions_rgba(np.zeros((0, 2)), (2, 3)).any()


def test_path_segments() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    seg = L.polyline_segments(path, z=0.1)
    assert seg.shape == (2, 2, 3) and seg.dtype == np.float32
    np.testing.assert_allclose(seg[0], [[0, 0, 0.1], [1, 0, 0.1]], atol=1e-6)
    np.testing.assert_allclose(seg[1], [[1, 0, 0.1], [1, 2, 0.1]], atol=1e-6)
    np.testing.assert_array_equal(seg[:-1, 1], seg[1:, 0])  # connected
    assert L.polyline_segments(np.zeros((1, 2))).shape == (0, 2, 3)
    assert L.polyline_segments(np.zeros((0, 2))).shape == (0, 2, 3)


def test_decimate_keeps_ends() -> None:
    p = np.stack([np.arange(1000.0), np.zeros(1000)], axis=1)
    d = L.decimate_polyline(p, 50)
    assert d.shape[0] <= 50
    np.testing.assert_array_equal(d[0], p[0])
    np.testing.assert_array_equal(d[-1], p[-1])
    assert L.decimate_polyline(p[:10], 50).shape == (10, 2)


def test_circle_segments() -> None:
    seg = L.circle_segments((1.0, 2.0), 0.5, z=0.0, n=32)
    assert seg.shape == (32, 2, 3)
    r = np.hypot(seg[..., 0] - 1.0, seg[..., 1] - 2.0)
    np.testing.assert_allclose(r, 0.5, atol=1e-5)


def test_scan_rays_and_hits() -> None:
    scan = LaserScan(
        angle_min=0.0,
        angle_max=math.pi,
        angle_increment=math.pi / 2,
        range_min=0.1,
        range_max=3.5,
        ranges=np.array([1.0, np.inf, 2.0]),
        stamp=0.0,
    )
    pose = Pose2D(1.0, 1.0, 0.0)
    hits, beams = L.scan_layers(pose, scan, z=0.02)
    assert hits.shape == (2, 3) and beams.shape == (2, 2, 3)
    np.testing.assert_allclose(hits[0], [2.0, 1.0, 0.02], atol=1e-6)
    np.testing.assert_allclose(hits[1], [-1.0, 1.0, 0.02], atol=1e-6)
    np.testing.assert_allclose(beams[:, 0, :2], [[1.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(beams[:, 1], hits)
    h0, b0 = L.scan_layers(pose, None)
    assert h0.shape == (0, 3) and b0.shape == (0, 2, 3)


def test_force_arrows_colours_and_scaling() -> None:
    pts, colours = L.force_arrows(
        (1.0, 2.0), (1.0, 0.0), (0.0, -0.2), (1.0, -0.2), z=0.3, max_length=0.8, reference=1.0
    )
    assert pts.shape == (3, 2, 3) and colours.shape == (3, 3)
    assert [tuple(c) for c in colours] == [L.ATTRACTIVE_RGB, L.REPULSIVE_RGB, L.TOTAL_RGB]
    assert len({tuple(c) for c in colours}) == 3
    np.testing.assert_allclose(pts[:, 0], [[1.0, 2.0, 0.3]] * 3, atol=1e-6)
    vec = pts[:, 1, :2] - pts[:, 0, :2]
    lengths = np.hypot(vec[:, 0], vec[:, 1])
    np.testing.assert_allclose(lengths[0], 0.8 * math.tanh(1.0), rtol=1e-5)
    np.testing.assert_allclose(lengths[1], 0.8 * math.tanh(0.2), rtol=1e-5)
    assert vec[1, 1] < 0 and abs(vec[1, 0]) < 1e-6  # direction kept
    assert np.all(lengths <= 0.8)
    zero = L.vectors_to_arrows(np.zeros((1, 2)), np.zeros((1, 2)))
    np.testing.assert_array_equal(zero[0, 0], zero[0, 1])


def test_force_field_grid_and_values() -> None:
    pts = L.field_grid((1.0, -1.0), half_size=1.5, n=15)
    assert pts.shape == (225, 2)
    assert np.all(np.abs(pts - [1.0, -1.0]) <= 1.5 + 1e-9)
    target = np.array([3.0, -1.0])
    f = L.force_field(
        pts,
        field=field_towards(target),
        target=target,
        obstacles=np.zeros((0, 2)),
        angle_increment=2 * math.pi / 360,
    )
    assert f.shape == (225, 2)
    # no obstacles: every arrow points at the target
    to_target = target - pts
    cos = np.sum(f * to_target, axis=1) / (
        np.linalg.norm(f, axis=1) * np.linalg.norm(to_target, axis=1)
    )
    np.testing.assert_allclose(cos, 1.0, atol=1e-9)
    # an obstacle point pushes nearby samples away from it
    obs = np.array([[1.0, -0.8]])
    f2 = L.force_field(
        np.array([[1.0, -1.0]]),
        field=field_towards(np.array([5.0, -1.0])),
        target=np.array([1.0, -1.0]),
        obstacles=obs,
        angle_increment=2 * math.pi / 360,
    )
    assert f2[0, 1] < 0


def field_towards(goal: np.ndarray) -> FieldState:
    p = Params()
    ctrl = ApfController(p.local_planner, p.robot)
    ctrl.set_goal(goal, None)
    return ctrl.field_state(0.0)


def test_the_drawn_field_is_the_applied_force_at_the_robot() -> None:
    """At every step of a run with adaptive rho0 and escapes (house without the costmap:
    the robot gets stuck twice), the field the studio draws, evaluated where the controller
    computed its command, equals the force it applied."""
    sc = load_scenario(SCENARIOS / "house.yaml")
    params = with_values(sc.params, {"inflation_layer.enabled": False})
    sim = sc.make_simulator(params=params)
    shrunk = escaped = 0
    worst = 0.0
    while not sim.done and sim.k < 2000:
        sim.step()
        snap = sim.snapshot
        if snap.field is None or snap.scan is None or snap.scan_pose is None:
            continue
        at = snap.scan_pose
        drawn = L.force_field(
            np.array([[at.x, at.y]]),
            field=snap.field,
            target=snap.lookahead,
            obstacles=snap.scan.points_world(at),
            angle_increment=snap.scan.angle_increment,
        )[0]
        worst = max(worst, float(np.max(np.abs(drawn - snap.forces.total))))
        shrunk += snap.field.rho0 < params.local_planner.rho0
        escaped += snap.field.rep_scale != 1.0
    assert sim.stuck_events >= 1 and escaped > 0 and shrunk > 0
    assert worst < 1e-9


def test_ray_ground_intersection() -> None:
    assert L.ray_ground_intersection((1.0, 2.0, 10.0), (0.0, 0.0, -1.0)) == (1.0, 2.0)
    x, y = L.ray_ground_intersection((0.0, 0.0, 4.0), (1.0, 0.0, -1.0))  # type: ignore[misc]
    assert x == pytest.approx(4.0) and y == pytest.approx(0.0)
    assert L.ray_ground_intersection((0.0, 0.0, 4.0), (0.0, 0.0, 1.0)) is None
    assert L.ray_ground_intersection((0.0, 0.0, 4.0), (1.0, 0.0, 0.0)) is None
    assert L.ray_ground_intersection((0.0, 0.0, math.nan), (0.0, 0.0, -1.0)) is None


def test_downsample_series() -> None:
    t = np.arange(5000.0)
    v = np.sin(t)
    v[3] = np.nan
    a, b = L.downsample_series((t, v), 100)
    assert a.shape == b.shape and a.shape[0] <= 100
    assert a[0] == 0 and a[-1] == 4999
    assert np.all(np.isfinite(b))
    c, d = L.downsample_series((t[:10], v[:10]), 100)
    assert c.shape[0] == 10 and d[3] == 0.0


def test_yaw_quaternion() -> None:
    w, x, y, z = L.yaw_wxyz(math.pi / 2)
    assert (x, y) == (0.0, 0.0)
    assert w == pytest.approx(math.cos(math.pi / 4)) and z == pytest.approx(math.sin(math.pi / 4))


def test_legend_lists_the_colours() -> None:
    md = L.legend_markdown()
    for label, (r, g, b), _a in L.LEGEND:
        assert label in md
        assert f"rgba({r},{g},{b}," in md


def test_polygon_outline_and_prism_body() -> None:
    import trimesh

    rect = [[0.25, 0.12], [-0.25, 0.12], [-0.25, -0.12], [0.25, -0.12]]
    seg = L.polygon_segments(rect, 0.02)
    assert seg.shape == (4, 2, 3)
    assert np.allclose(seg[-1, 1, :2], rect[0])  # closed
    # a non-convex (arrow-like) footprint: the ear clipper must not fill the notch
    arrow = [[0.2, 0.0], [0.05, 0.15], [-0.15, 0.1], [-0.05, 0.0], [-0.15, -0.1], [0.05, -0.15]]
    for poly, area in ((rect, 0.5 * 0.24), (arrow, None)):
        v, f = L.prism_mesh(poly, 0.16)
        mesh = trimesh.Trimesh(v, f, process=False)
        assert mesh.is_watertight and mesh.is_winding_consistent
        p = np.asarray(poly)
        shoelace = 0.5 * abs(
            np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
        )
        assert mesh.volume == pytest.approx(shoelace * 0.16, rel=1e-5)
        if area is not None:
            assert shoelace == pytest.approx(area)
