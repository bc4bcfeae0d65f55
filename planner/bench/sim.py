"""Simulation speed benchmark: simulated steps per wall second and the real-time factor.

Runs a scenario headless (20 Hz control loop, 360-beam laser by default) after one warm-up
run (JIT caches loaded), times whole runs and reports ``steps_per_second`` and
``real_time_factor`` (simulated seconds per wall second). Also runs the house route across a
large tiled map (:func:`planner.world.mapgen.tiled_house`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from planner.config.params import Params
from planner.sim.scenario import Scenario, load_scenario
from planner.sim.simulator import Simulator
from planner.types import Pose2D
from planner.world.mapgen import SUGGESTED_POSES, tiled_house


@dataclass(frozen=True)
class SimBenchResult:
    name: str
    steps: int
    sim_time: float
    wall_time: float
    status: str
    map_cells: int

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "steps": self.steps,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "status": self.status,
            "map_cells": self.map_cells,
            "steps_per_second": self.steps_per_second,
            "real_time_factor": self.real_time_factor,
        }


def _time_runs(name: str, make: object, repeat: int) -> SimBenchResult:
    assert callable(make)
    warm: Simulator = make()
    warm.run()  # loads the compiled kernels, builds caches
    steps = 0
    sim_time = 0.0
    wall = 0.0
    status = ""
    cells = 0
    for _ in range(repeat):
        sim: Simulator = make()
        t0 = time.perf_counter()
        sim.run()
        wall += time.perf_counter() - t0
        steps += sim.k
        sim_time += sim.t
        status = sim.status
        cells = sim.grid.width * sim.grid.height
    return SimBenchResult(name, steps, sim_time, wall, status, cells)


def bench_scenario(scenario: Scenario, *, repeat: int = 3) -> SimBenchResult:
    """Time ``repeat`` full runs of a scenario (simulator construction excluded)."""
    return _time_runs(scenario.name, scenario.make_simulator, repeat)


def bench_large_map(*, params: Params | None = None, repeat: int = 1) -> SimBenchResult:
    """The house route stretched over a 4 x 4 tiled house (800 x 640 cells, 40 x 32 m)."""
    grid = tiled_house(4, 4)
    (sx, sy), (gx, gy) = SUGGESTED_POSES["house"]
    tw = 10.0
    th = 8.0
    p = params or Params()
    from dataclasses import replace

    p = replace(p, simulation=replace(p.simulation, time_limit=900.0))

    def make() -> Simulator:
        return Simulator(grid, start=Pose2D(sx, sy, 0.0), goal=(gx + 3 * tw, gy + 3 * th), params=p)

    return _time_runs("tiled_house_4x4", make, repeat)


def default_scenario_path() -> Path:
    return Path(__file__).resolve().parents[2] / "maps" / "scenarios" / "house.yaml"


def run_sim_bench(
    scenario_path: str | None = None, *, repeat: int = 3, large: bool = True
) -> dict[str, object]:
    """The ``hybrid-planner bench sim`` result: one entry per map, plus the headline keys
    ``steps_per_second`` and ``real_time_factor`` of the first (the scenario)."""
    sc = load_scenario(scenario_path or default_scenario_path())
    results = [bench_scenario(sc, repeat=repeat)]
    if large:
        results.append(bench_large_map(params=sc.params, repeat=1))
    head = results[0]
    return {
        "steps_per_second": head.steps_per_second,
        "real_time_factor": head.real_time_factor,
        "control_hz": 1.0 / sc.params.local_planner.dt,
        "laser_beams": sc.params.laser.num_beams,
        "results": [r.to_dict() for r in results],
    }
