"""World != map benchmark (``hybrid-planner bench layer``): the obstacle layer's cost per scan,
the simulator's speed with the layer on, and runs on generated worlds the robot's map does not
match (mapless and stale), with the obstacle layer on and off.

* ``layer``: a 1000 x 1000 map (50 x 50 m, random boxes, fixed seed); a robot drives a curve
  through it and 360-beam scans (3.5 m, 1 cm noise) are simulated beforehand; then each scan
  goes into the layered costmap (obstacle layer + incremental inflation) and is timed. The
  reference in the same process: a full re-inflation of the same master grid (what a
  layer that inflated everything again would cost per scan). Both for a map that knows the
  boxes and for a free (mapless) one.
* ``sim``: the house scenario's real-time factor (20 Hz, 360 beams) with the layer off, on
  (``update_frequency`` 5 Hz, the default) and on at every scan (``update_frequency`` 0), each
  the median of ``repeat`` timed runs after a warm-up, all in one process.
* ``worlds``: ``n`` cluttered worlds per kind from :func:`planner.world.clutter.cluttered_field`
  (12 x 6 m, 7 % cover, seeds ``seed..``): ``mapless`` (``map: none``, all unknown) and
  ``stale`` (the map has the world's clutter minus a second layer of boxes the world has, plus
  a third layer the world no longer has). Each runs with the fix on (obstacle layer; for
  mapless also track_unknown_space, inf_is_valid, allow_unknown; for stale maps
  combination_method 0, overwrite, so seen-free cells clear the walls that are gone, and
  ``on_max``, the default max combination, for comparison) and off; success, collisions,
  time to goal (reached runs only) and wall time per run.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.config.params import Params, with_values
from planner.sim.lidar import LaserConfig, simulate_scan
from planner.sim.scenario import load_scenario
from planner.sim.simulator import Simulator
from planner.types import Pose2D
from planner.world.clutter import cluttered_field
from planner.world.costmap import inflate
from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OccupancyGrid
from planner.world.layered_costmap import LayeredCostmap
from planner.world.obstacle_layer import ObstacleLayerOptions
from planner.world.unmapped import mapless_grid

MAPLESS_FIX = {
    "obstacle_layer.use_obstacle_layer": True,
    "obstacle_layer.track_unknown_space": True,
    "obstacle_layer.inf_is_valid": True,
}
MAPLESS_BASE = {"astar_global.allow_unknown": True, "inflation_layer.unknown_mode": "unknown"}
STALE_FIX = {"obstacle_layer.use_obstacle_layer": True}


def _boxes(size: int, seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    data = np.zeros((size, size), np.int8)
    for _ in range(n):
        x, y = rng.integers(0, size, 2)
        s = int(rng.integers(2, 12))
        data[y : y + s, x : x + s] = OCC_OCCUPIED
    return data


def bench_layer(*, size: int = 1000, scans: int = 400, seed: int = 0) -> dict[str, Any]:
    """Time the layered costmap's update per scan on a ``size`` x ``size`` map (module doc)."""
    data = _boxes(size, seed, size * 3)
    res = 0.05
    # the drive: a curve from the middle, 1.3 cm per scan (0.26 m/s at 20 Hz)
    x, y, th = 0.5 * size * res, 0.5 * size * res, 0.3
    poses = []
    for _ in range(scans + 1):
        x += 0.013 * math.cos(th)
        y += 0.013 * math.sin(th)
        th += 0.01
        poses.append(Pose2D(x, y, th))
    # keep the boxes off the drive (0.4 m either side)
    ys, xs = np.mgrid[0:size, 0:size]
    cx, cy = (xs + 0.5) * res, (ys + 0.5) * res
    for p in poses[::10]:
        data[(cx - p.x) ** 2 + (cy - p.y) ** 2 < 0.4**2] = OCC_FREE
    world = OccupancyGrid(data, resolution=res)
    cfg = LaserConfig(num_beams=360, range_min=0.12, range_max=3.5, noise_std=0.01)
    rng = np.random.default_rng(seed)
    occ = data >= 65
    sweep = [(p, simulate_scan(occ, world.geometry, p, cfg, rng=rng)) for p in poses]
    out: dict[str, Any] = {"map_cells": size * size, "scans": scans, "beams": 360}
    for label, known in (("mapped", world), ("mapless", mapless_grid(world, fill="free"))):
        lc = LayeredCostmap(
            known,
            inscribed_radius=0.155,
            inflation_radius=0.55,
            cost_scaling_factor=10.0,
            lethal_threshold=65,
            layer=ObstacleLayerOptions(),
        )
        times = []
        changed = 0
        for i, (p, s) in enumerate(sweep):
            t0 = time.perf_counter()
            n = lc.update_scan(
                s.ranges,
                angle_min=s.angle_min,
                angle_increment=s.angle_increment,
                range_min=s.range_min,
                range_max=s.range_max,
                sensor=(p.x, p.y, p.theta),
                robot=(p.x, p.y, p.theta),
            )
            dt = time.perf_counter() - t0
            if i:  # the first call loads the compiled kernels
                times.append(dt)
                changed += n
        ref = []
        master = lc.master_grid()
        for _ in range(3):
            t0 = time.perf_counter()
            inflate(
                master,
                inscribed_radius=0.155,
                inflation_radius=0.55,
                cost_scaling_factor=10.0,
                unknown_mode="unknown",
            )
            ref.append(time.perf_counter() - t0)
        per = statistics.median(times)
        out[label] = {
            "update_ms_median": per * 1e3,
            "update_ms_p90": float(np.percentile(times, 90)) * 1e3,
            "changed_cells_per_scan": changed / scans,
            "full_inflation_ms": statistics.median(ref) * 1e3,
            "speedup_vs_full_inflation": statistics.median(ref) / per,
        }
    return out


def bench_sim(*, repeat: int = 3) -> dict[str, Any]:
    """The house scenario's real-time factor with the layer off / on (5 Hz) / on (every scan)."""
    sc = load_scenario(_scenario_path("house"))
    variants: dict[str, dict[str, Any]] = {
        "layer_off": {},
        "layer_on_5hz": {"obstacle_layer.use_obstacle_layer": True},
        "layer_on_every_scan": {
            "obstacle_layer.use_obstacle_layer": True,
            "obstacle_layer.update_frequency": 0.0,
        },
    }
    out: dict[str, Any] = {}
    for name, vals in variants.items():
        p = with_values(sc.params, vals)
        sc.make_simulator(params=p).run()  # warm-up
        rtf = []
        status = ""
        for _ in range(repeat):
            sim = sc.make_simulator(params=p)
            t0 = time.perf_counter()
            sim.run()
            rtf.append(sim.t / (time.perf_counter() - t0))
            status = sim.status
        out[name] = {"real_time_factor_median": statistics.median(rtf), "status": status}
    base = out["layer_off"]["real_time_factor_median"]
    for name in out:
        out[name]["ratio_to_layer_off"] = out[name]["real_time_factor_median"] / base
    return out


def _scenario_path(name: str) -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[2] / "maps" / "scenarios" / f"{name}.yaml")


@dataclass
class _Tally:
    runs: int = 0
    reached: int = 0
    collisions: int = 0
    times: list[float] = field(default_factory=list)
    wall: float = 0.0

    def row(self) -> dict[str, Any]:
        return {
            "runs": self.runs,
            "success": self.reached / self.runs if self.runs else math.nan,
            "collisions": self.collisions,
            "time_to_goal_median_s": statistics.median(self.times) if self.times else None,
            "wall_s_per_run": self.wall / self.runs if self.runs else math.nan,
        }


def _stale(
    seed: int,
) -> tuple[OccupancyGrid, OccupancyGrid, tuple[float, float], tuple[float, float]]:
    """(world, map, start, goal): the map misses the boxes of a second field and has those of a
    third the world no longer has."""
    base = cluttered_field(12.0, 6.0, density=0.05, seed=seed)
    for k in range(20):
        extra = cluttered_field(12.0, 6.0, density=0.03, seed=10_000 + seed * 31 + k).grid.data
        gone = cluttered_field(12.0, 6.0, density=0.03, seed=20_000 + seed * 31 + k).grid.data
        w = base.grid.data.copy()
        w[(extra == OCC_OCCUPIED) & (w == OCC_FREE)] = OCC_OCCUPIED
        m = base.grid.data.copy()
        m[(gone == OCC_OCCUPIED) & (m == OCC_FREE)] = OCC_OCCUPIED
        from planner.world.clutter import _joined

        if _joined(w, base.start, base.goal, 0.2) and _joined(m, base.start, base.goal, 0.2):
            g = base.grid
            return (
                OccupancyGrid(w, resolution=g.resolution, origin=g.origin, source="stale-world"),
                OccupancyGrid(m, resolution=g.resolution, origin=g.origin, source="stale-map"),
                base.start,
                base.goal,
            )
    raise ValueError(f"no joined stale world for seed {seed}")


def bench_worlds(*, n: int = 10, seed: int = 0) -> dict[str, Any]:
    """Mapless and stale-map runs on ``n`` generated worlds per kind, fix on and off."""
    out: dict[str, Any] = {}
    for kind in ("mapless", "stale"):
        labels = ("on", "off") if kind == "mapless" else ("on", "on_max", "off")
        tallies = {k: _Tally() for k in labels}
        for i in range(n):
            s = seed + i
            if kind == "mapless":
                w = cluttered_field(12.0, 6.0, density=0.07, seed=s)
                world, known = w.grid, mapless_grid(w.grid, fill="unknown")
                start, goal = w.start, w.goal
                variants: list[tuple[str, dict[str, Any]]] = [
                    ("on", {**MAPLESS_BASE, **MAPLESS_FIX}),
                    ("off", dict(MAPLESS_BASE)),
                ]
            else:
                world, known, start, goal = _stale(s)
                # a stale map's walls that are gone are cleared only by combination_method 0
                variants = [
                    ("on", {**STALE_FIX, "obstacle_layer.combination_method": 0}),
                    ("on_max", dict(STALE_FIX)),
                    ("off", {}),
                ]
            for label, vals in variants:
                p = with_values(Params(), {**vals, "simulation.time_limit": 120.0})
                sim = Simulator(
                    known,
                    start=Pose2D(start[0], start[1], 0.0),
                    goal=goal,
                    params=p,
                    world=world,
                    mapless=kind == "mapless",
                )
                t0 = time.perf_counter()
                sim.run()
                tally = tallies[label]
                tally.wall += time.perf_counter() - t0
                tally.runs += 1
                tally.collisions += sim.collisions
                if sim.status == "reached" and sim.reached_t is not None:
                    tally.reached += 1
                    tally.times.append(sim.reached_t)
        out[kind] = {k: t.row() for k, t in tallies.items()}
    return out


def format_report(result: dict[str, Any]) -> str:
    """The benchmark as text tables."""
    lines = []
    lay = result.get("layer")
    if lay:
        lines.append(
            f"obstacle layer update, {lay['map_cells']:,} cells, {lay['beams']} beams, "
            f"{lay['scans']} scans"
        )
        lines.append(
            f"{'map':<9}{'ms/scan':>9}{'p90':>8}{'cells/scan':>12}{'full infl. ms':>15}{'x':>8}"
        )
        for k in ("mapped", "mapless"):
            r = lay[k]
            lines.append(
                f"{k:<9}{r['update_ms_median']:>9.3f}{r['update_ms_p90']:>8.3f}"
                f"{r['changed_cells_per_scan']:>12.1f}{r['full_inflation_ms']:>15.2f}"
                f"{r['speedup_vs_full_inflation']:>8.0f}"
            )
    sim = result.get("sim")
    if sim:
        lines.append("")
        lines.append("house scenario, 20 Hz, 360 beams: real-time factor (median)")
        for k, r in sim.items():
            lines.append(
                f"  {k:<22}{r['real_time_factor_median']:>8.0f}x  "
                f"({r['ratio_to_layer_off']:.2f} of layer off, {r['status']})"
            )
    worlds = result.get("worlds")
    if worlds:
        lines.append("")
        head = f"{'kind':<9}{'fix':<5}{'runs':>5}{'success':>9}{'collisions':>11}"
        lines.append(head.replace("fix  ", "fix     ") + f"{'t goal s':>10}{'wall s':>8}")
        for kind, rows in worlds.items():
            for fix, r in rows.items():
                tg = r["time_to_goal_median_s"]
                lines.append(
                    f"{kind:<9}{fix:<8}{r['runs']:>5}{r['success']:>9.0%}{r['collisions']:>11}"
                    f"{'-' if tg is None else f'{tg:.1f}':>10}{r['wall_s_per_run']:>8.2f}"
                )
    return "\n".join(lines)
