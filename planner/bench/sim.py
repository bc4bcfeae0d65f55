"""Simulation speed benchmark: steps per wall second and the real-time factor, for the whole
step and for the laser alone, with the spread over repeats.

For each map (a scenario, by default the house; and the house route across a large tiled map,
:func:`planner.world.mapgen.tiled_house`) it

- runs the scenario once untimed (compiled kernels loaded, caches built), then ``repeat``
  timed runs of the whole step (sense, plan when needed, control, integrate, check; the
  simulator's construction excluded and timed apart as ``setup_s``);
- replays the laser alone on the poses of the last run (the simulator's own laser model,
  ray caster, prepared once as in the simulator, dynamic obstacles at their times and seeded
  noise; the scan without its hits), ``repeat`` times, and the
  same scans with the reference cell walk (:func:`planner.sim.cell_walk.cast_rays`'s exact
  traversal, no acceleration) in the same process, so the speed-up is a ratio measured
  side by side.

Each figure is reported as the median with the min and max over the repeats. The real-time
factor is simulated seconds per wall second (steps/s times the control period). One process,
one thread: it is a single-core figure. Per CPU second figures (this process's CPU time) are
reported too: on a shared machine wall time also counts the waits for a core.
"""

from __future__ import annotations

import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from planner.config.params import Params
from planner.sim.lidar import PreparedLaser, RayCaster
from planner.sim.scenario import Scenario, load_scenario
from planner.sim.simulator import Simulator
from planner.types import Pose2D
from planner.world.mapgen import SUGGESTED_POSES, tiled_house


@dataclass(frozen=True)
class Spread:
    """Median, min and max of one figure over the repeats."""

    median: float
    min: float
    max: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Spread:
        return cls(float(statistics.median(values)), float(min(values)), float(max(values)))

    def to_dict(self) -> dict[str, float]:
        return {"median": self.median, "min": self.min, "max": self.max}


@dataclass(frozen=True)
class SimBenchResult:
    """One map's figures. ``steps_per_second`` and ``real_time_factor`` are the medians
    over the repeats of the whole step; ``laser_*`` the laser alone (scans/s, and scans/s
    times the control period); ``reference_scans_per_second`` the reference cell walk on
    the same scans."""

    name: str
    steps: int  # steps of one run
    sim_time: float  # simulated seconds of one run
    wall_times: tuple[float, ...]  # one per timed run, s
    cpu_times: tuple[float, ...]  # this process's CPU time of each timed run, s
    status: str
    map_cells: int
    dt: float
    setup_s: Spread  # building the simulator (costmap, clearance, ray caster, planner), s
    laser_scans_per_second: Spread
    reference_scans_per_second: Spread
    laser_scans_per_cpu_second: Spread
    laser_beams: int

    @property
    def steps_per_second(self) -> float:
        return self.steps_spread.median

    @property
    def steps_spread(self) -> Spread:
        return Spread.of([self.steps / w if w > 0 else float("inf") for w in self.wall_times])

    @property
    def real_time_factor(self) -> float:
        return self.steps_per_second * self.dt

    @property
    def cpu_spread(self) -> Spread:
        """Steps per second of this process's CPU time (what one core does when the
        machine is shared and wall time includes waiting for a core)."""
        return Spread.of([self.steps / c if c > 0 else float("inf") for c in self.cpu_times])

    @property
    def laser_real_time_factor(self) -> float:
        return self.laser_scans_per_second.median * self.dt

    @property
    def laser_speedup(self) -> float:
        """The laser's median scans/s over the reference cell walk's."""
        return self.laser_scans_per_second.median / self.reference_scans_per_second.median

    def to_dict(self) -> dict[str, object]:
        sp = self.steps_spread
        rtf = Spread(sp.median * self.dt, sp.min * self.dt, sp.max * self.dt)
        ls = self.laser_scans_per_second
        return {
            "name": self.name,
            "steps": self.steps,
            "sim_time": self.sim_time,
            "repeats": len(self.wall_times),
            "wall_times": list(self.wall_times),
            "status": self.status,
            "map_cells": self.map_cells,
            "control_period": self.dt,
            "steps_per_second": sp.median,
            "real_time_factor": rtf.median,
            "whole_step": {
                "steps_per_second": sp.to_dict(),
                "real_time_factor": rtf.to_dict(),
                "steps_per_cpu_second": self.cpu_spread.to_dict(),
            },
            "laser": {
                "beams": self.laser_beams,
                "scans_per_second": ls.to_dict(),
                "real_time_factor": {
                    "median": ls.median * self.dt,
                    "min": ls.min * self.dt,
                    "max": ls.max * self.dt,
                },
                "reference_scans_per_second": self.reference_scans_per_second.to_dict(),
                "scans_per_cpu_second": self.laser_scans_per_cpu_second.to_dict(),
                "speedup_vs_reference": self.laser_speedup,
            },
            "setup_s": self.setup_s.to_dict(),
        }


def _laser_replay(sim: Simulator, *, reference: bool) -> tuple[float, float]:
    """Scans per wall second and per CPU second over the poses of ``sim``'s run (its laser,
    caster, obstacles and a fresh seeded RNG); ``reference``: the plain cell walk instead of
    the caster."""
    hist = sim.history()
    poses = [Pose2D(float(r[1]), float(r[2]), float(r[3])) for r in hist[:-1]]
    times = hist[:-1, 0]
    obstacles = sim.obstacles
    xy = [obstacles.positions(float(t)) for t in times]
    radii = obstacles.radii
    rng = np.random.default_rng(sim.params.simulation.seed)
    caster: RayCaster | None = None if reference else sim._caster
    # prepared once, as the simulator's laser is (the scan alone, without its hits)
    laser = PreparedLaser(sim.static.occupied, sim.world.geometry, sim.laser, caster=caster)
    t0 = time.perf_counter()
    c0 = time.process_time()
    for pose, oxy in zip(poses, xy, strict=True):
        laser.scan(pose, obstacles_xy=oxy, obstacles_r=radii, rng=rng, with_hits=False)
    cpu = time.process_time() - c0
    wall = time.perf_counter() - t0
    n = len(poses)
    return (n / wall if wall > 0 else float("inf"), n / cpu if cpu > 0 else float("inf"))


def _bench(name: str, make: Callable[[], Simulator], repeat: int) -> SimBenchResult:
    warm = make()
    warm.run()  # loads the compiled kernels, builds caches
    walls: list[float] = []
    cpus: list[float] = []
    setups: list[float] = []
    sim = warm
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim = make()
        t1 = time.perf_counter()
        c1 = time.process_time()
        sim.run()
        cpus.append(time.process_time() - c1)
        walls.append(time.perf_counter() - t1)
        setups.append(t1 - t0)
    _laser_replay(sim, reference=True)  # warm both paths
    lasers = [_laser_replay(sim, reference=False) for _ in range(repeat)]
    refs = [_laser_replay(sim, reference=True)[0] for _ in range(repeat)]
    return SimBenchResult(
        name=name,
        steps=sim.k,
        sim_time=sim.t,
        wall_times=tuple(walls),
        cpu_times=tuple(cpus),
        status=sim.status,
        map_cells=sim.static.occupied.size,
        dt=sim.params.local_planner.dt,
        setup_s=Spread.of(setups),
        laser_scans_per_second=Spread.of([w for w, _ in lasers]),
        reference_scans_per_second=Spread.of(refs),
        laser_scans_per_cpu_second=Spread.of([c for _, c in lasers]),
        laser_beams=sim.laser.num_beams,
    )


def bench_scenario(scenario: Scenario, *, repeat: int = 5) -> SimBenchResult:
    """Time ``repeat`` full runs of a scenario and its laser alone."""
    return _bench(scenario.name, scenario.make_simulator, repeat)


def bench_large_map(*, params: Params | None = None, repeat: int = 3) -> SimBenchResult:
    """The house route stretched over a 4 x 4 tiled house (800 x 640 cells, 40 x 32 m)."""
    grid = tiled_house(4, 4)
    (sx, sy), (gx, gy) = SUGGESTED_POSES["house"]
    tw = 10.0
    th = 8.0
    p = params or Params()
    p = replace(p, simulation=replace(p.simulation, time_limit=900.0))

    def make() -> Simulator:
        return Simulator(grid, start=Pose2D(sx, sy, 0.0), goal=(gx + 3 * tw, gy + 3 * th), params=p)

    return _bench("tiled_house_4x4", make, repeat)


def collision_check_cost(
    scenario: Scenario, footprint: str, *, rounds: int = 5
) -> dict[str, float]:
    """Median time (s) of one collision check (the simulator's clearance of the body to the
    world), disc versus polygon, over the poses of one run of the scenario (same poses,
    same process, compiled kernels warmed up): ``disc_s``, ``polygon_s`` and their ratio."""
    from planner.config.params import with_values

    sim = scenario.make_simulator()
    sim.run()
    poses = [Pose2D(float(x), float(y), float(th)) for _t, x, y, th, *_ in sim.history()]
    disc = sim.footprint
    poly = with_values(sim.params, {"apf_local.footprint": footprint})
    from planner.navigation.setup import robot_footprint

    fp = robot_footprint(poly)
    static = sim.static

    def per_call(f: Any) -> float:
        static.of_footprint(f, poses[0])  # compile / warm
        times = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            for q in poses:
                static.of_footprint(f, q)
            times.append((time.perf_counter() - t0) / len(poses))
        return statistics.median(times)

    d, p = per_call(disc), per_call(fp)
    return {"disc_s": d, "polygon_s": p, "polygon_over_disc": p / d, "poses": len(poses)}


def default_scenario_path() -> Path:
    return Path(__file__).resolve().parents[2] / "maps" / "scenarios" / "house.yaml"


def run_sim_bench(
    scenario: str | Scenario | None = None,
    *,
    repeat: int = 5,
    large: bool = True,
    footprint: str | None = None,
    obstacle_layer: bool = False,
) -> dict[str, Any]:
    """The ``hybrid-planner bench sim`` result: one entry per map, plus the headline keys
    ``steps_per_second`` and ``real_time_factor`` (medians of the first map, the scenario,
    whole step) and ``laser_scans_per_second`` (its laser alone). ``scenario``: a path, a
    loaded scenario (the CLI's ``--robot`` / ``--sensor`` / ``--set`` applied), or None
    for the house. The large map runs the house route with the scenario's parameters.

    ``footprint`` (a ``footprint`` parameter value): also time the scenario with that
    polygon footprint, right after the scenario as it is (same process), and report
    ``footprint_speed_ratio`` = its median steps per second over the reference's.

    ``obstacle_layer``: also time the scenario with the laser obstacle layer on
    (``obstacle_layer.use_obstacle_layer``, its other settings as the scenario has them:
    ``update_frequency`` 5 Hz by default), right after the scenario as it is, and report
    ``obstacle_layer_real_time_factor`` and ``obstacle_layer_speed_ratio`` (its median steps
    per second over the scenario's as it is, same process). A scenario that already has the
    layer on is timed with it off as the reference.

    The kernels run on numba's JIT (:func:`planner.kernels.prefer_jit`), as in a sweep
    worker: this measures the steady state, not the cold start."""
    from planner.kernels import prefer_jit

    prefer_jit()
    if isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = load_scenario(scenario or default_scenario_path())
    results = [bench_scenario(sc, repeat=repeat)]
    ratio: float | None = None
    if footprint is not None:
        from planner.config.params import with_values

        poly = sc.with_changes(
            name=f"{sc.name}+footprint",
            params=with_values(sc.params, {"apf_local.footprint": footprint}),
        )
        results.append(bench_scenario(poly, repeat=repeat))
        ratio = results[-1].steps_per_second / results[0].steps_per_second
        check = collision_check_cost(sc, footprint)
    layer: dict[str, object] = {}
    if obstacle_layer:
        from planner.config.params import with_values

        on = sc.params.obstacle_layer.use_obstacle_layer
        ref = (
            sc
            if not on
            else sc.with_changes(
                name=f"{sc.name}-layer",
                params=with_values(sc.params, {"obstacle_layer.use_obstacle_layer": False}),
            )
        )
        if on:
            results.insert(0, bench_scenario(ref, repeat=repeat))
        lay = sc.with_changes(
            name=f"{sc.name}+obstacle_layer",
            params=with_values(sc.params, {"obstacle_layer.use_obstacle_layer": True}),
        )
        lres = bench_scenario(lay, repeat=repeat)
        if on:
            results[1] = lres
        else:
            results.append(lres)
        base = results[0]
        layer = {
            "obstacle_layer_real_time_factor": lres.real_time_factor,
            "obstacle_layer_real_time_factor_per_cpu_second": lres.cpu_spread.median * lres.dt,
            "obstacle_layer_speed_ratio": lres.steps_per_second / base.steps_per_second,
            "obstacle_layer_cpu_ratio": lres.cpu_spread.median / base.cpu_spread.median,
            "obstacle_layer_update_frequency": sc.params.obstacle_layer.update_frequency,
        }
    if large:
        results.append(bench_large_map(params=sc.params, repeat=max(1, min(repeat, 3))))
    head = results[0]
    extra: dict[str, object] = (
        {} if ratio is None else {"footprint_speed_ratio": ratio, "collision_check": check}
    )
    extra.update(layer)
    return {
        **extra,
        "steps_per_second": head.steps_per_second,
        "real_time_factor": head.real_time_factor,
        "laser_scans_per_second": head.laser_scans_per_second.median,
        "control_hz": 1.0 / sc.params.local_planner.dt,
        "laser_beams": sc.params.laser.num_beams,
        "repeat": repeat,
        "python": interpreter(),
        "results": [r.to_dict() for r in results],
    }


def interpreter() -> dict[str, str]:
    """The interpreter the figures are of: its version and executable (the Python between
    the kernels runs at its speed: builds of one version differ by ~10 % on the whole step)."""
    return {"version": platform.python_version(), "executable": sys.executable}
