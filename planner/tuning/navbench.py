"""``hybrid-planner bench nav``: a navigation benchmark anyone can reproduce.

Suites:

* ``barn``: generated cluttered worlds (:mod:`planner.world.barn`, BARN's published method,
  our own generator); success = within 1 m of the goal (``xy_goal_tolerance``) within
  100 s without a collision; BARN's metric per world
  ``success * OT / clip(T, 2 OT, 8 OT)`` with ``OT = ref_length / 2 m/s`` (at most 0.5);
* ``dynamic``: the moving-obstacle behaviours of :mod:`planner.sim.dynamic_worlds`, one world
  per seed; the row also counts the collisions the robot caused
  (``robot_collisions``: it was moving towards the obstacle; being run into is not);
* ``scenarios``: the bundled real-map scenarios (``maps/scenarios``), OT from the first
  plan's length.

Modes: ``known`` (the map is the world), ``stale`` (30 % of the field's obstacle blobs are
missing from the map; barn only), ``mapless`` (an all-free map; the laser alone, kept in the
obstacle layer, ``use_obstacle_layer``: a rolling memory of what was seen, as BARN's DWA
baseline keeps a rolling costmap; without it every replan forgets what the last scan no
longer shows and the plan flips between routes). Speed caps
set ``max_speed`` and ``max_vel_x``. ``fixes off`` switches off this issue's fixes
(regulation, prediction, tracking); the other fixes stay on.

A run is a pure function of its case (suite, mode, speed, fixes, world index, seed), so the
runs go to the sweep backends (:mod:`planner.tuning.execution`: local processes or Dask) in
batches. A row per (suite, mode, max_speed, fixes):
``{"suite", "mode", "max_speed", "fixes", "worlds", "success", "collision", "timeout",
"mean_time", "metric", "robot_collisions"}`` (``timeout`` counts every run that neither
reached the goal nor collided: timed out, stuck or without a path; ``mean_time`` over the
successful runs, null if none).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.config.params import Params, default_params, with_values

SUITES = ("barn", "dynamic", "scenarios")
MODES = ("known", "stale", "mapless")
#: this issue's fixes, switched off by ``fixes off``
FIX_KEYS = (
    "use_regulated_linear_velocity_scaling",
    "use_cost_regulated_linear_velocity_scaling",
    "use_approach_linear_velocity_scaling",
    "use_collision_detection",
    "use_obstacle_tracking",
)
TIME_LIMIT = 100.0
GOAL_TOLERANCE = 1.0
OT_SPEED = 2.0
DYNAMIC_SEEDS = 20


@dataclass(frozen=True)
class NavCase:
    """One run: ``index`` is the world (barn), the seed (dynamic: with ``kind``) or the
    scenario file (scenarios: ``kind``)."""

    suite: str
    mode: str
    max_speed: float
    fixes: bool
    index: int
    kind: str = ""
    suite_seed: int = 0
    #: parameter overrides ``(node.key, value)`` of ``--params`` (before the bench's own)
    overrides: tuple[tuple[str, Any], ...] = ()


#: what the mapless mode sets on top of the parameters (a robot without a map keeps what it saw)
MAPLESS_VALUES: dict[str, Any] = {"use_obstacle_layer": True}


def bench_params(
    max_speed: float,
    fixes: bool,
    *,
    base: Params | None = None,
    mode: str = "known",
    overrides: Sequence[tuple[str, Any]] = (),
) -> Params:
    """The benchmark's parameters: ``overrides`` (a ``--params`` file's) on ``base``, then
    the speed cap, 1 m goal tolerance, 100 s, fixes on/off (and :data:`MAPLESS_VALUES` in
    ``mapless`` mode)."""
    base = base or default_params()
    if overrides:
        base = with_values(base, dict(overrides))
    values: dict[str, Any] = {
        "max_speed": max_speed,
        "max_vel_x": max_speed,
        "xy_goal_tolerance": GOAL_TOLERANCE,
        "time_limit": TIME_LIMIT,
    }
    if mode == "mapless":
        values.update(MAPLESS_VALUES)
    if not fixes:
        values.update({k: False for k in FIX_KEYS})
    return with_values(base, values)


def barn_metric(success: bool, t: float | None, ot: float) -> float:
    """BARN's score of one run: ``success * OT / clip(T, 2 OT, 8 OT)``."""
    if not success or t is None or ot <= 0:
        return 0.0
    return ot / min(max(t, 2.0 * ot), 8.0 * ot)


def _simulator(case: NavCase) -> tuple[Any, float | None]:
    """The simulator of a case and its OT (None: from the first plan)."""
    from planner.sim.simulator import Simulator
    from planner.world.unmapped import mapless_grid

    if case.suite == "barn":
        from planner.world.barn import generate_world, stale_map

        w = generate_world(case.suite_seed, case.index)
        p = bench_params(case.max_speed, case.fixes, mode=case.mode, overrides=case.overrides)
        if case.mode == "known":
            grid, world = w.grid, None
        elif case.mode == "stale":
            grid, world = stale_map(w, seed=case.index), w.grid
        else:
            grid, world = mapless_grid(w.grid), w.grid
        sim = Simulator(
            grid, start=w.start, goal=w.goal, params=p, world=world, mapless=case.mode == "mapless"
        )
        return sim, w.ref_length / OT_SPEED
    if case.suite == "dynamic":
        from planner.sim.dynamic_worlds import dynamic_world

        dw = dynamic_world(case.kind, case.index)
        p = bench_params(case.max_speed, case.fixes, mode=case.mode, overrides=case.overrides)
        if case.mode == "mapless":
            grid, world = mapless_grid(dw.grid), dw.grid
        else:
            grid, world = dw.grid, None
        sim = Simulator(
            grid,
            start=dw.start,
            goal=dw.goal,
            params=p,
            obstacles=dw.obstacles,
            world=world,
            mapless=case.mode == "mapless",
        )
        return sim, None
    from planner.sim.scenario import load_scenario

    sc = load_scenario(case.kind)
    p = bench_params(
        case.max_speed, case.fixes, base=sc.params, mode=case.mode, overrides=case.overrides
    )
    if case.mode == "mapless":
        sim = Simulator(
            mapless_grid(sc.map.grid),
            start=sc.start,
            goal=sc.goal,
            params=p,
            obstacles=sc.obstacles,
            world=sc.map.grid,
            mapless=True,
        )
    else:
        sim = sc.make_simulator(params=p)
    return sim, None


def run_case(case: NavCase) -> dict[str, Any]:
    """Run one case; returns its flat result (status, time, metric, collision cause)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    sim, ot = _simulator(case)
    m = sim.run()
    cpu = time.process_time() - c0
    if ot is None:
        ot = (m.path_length or 0.0) / OT_SPEED
    success = m.status == "reached"
    t = m.time_to_goal if success else None
    return {
        "suite": case.suite,
        "mode": case.mode,
        "max_speed": case.max_speed,
        "fixes": case.fixes,
        "world": Path(case.kind).stem if case.kind else str(case.index),
        "index": case.index,
        "status": m.status,
        "success": success,
        "collision": m.status == "collision",
        "collision_cause": sim.collision_cause,
        "time": t,
        "ot": ot,
        "metric": barn_metric(success, t, ot),
        "wall_time": time.perf_counter() - t0,
        # the worker's CPU seconds for the run (world, simulator, steps), and its steps
        "cpu_time": cpu,
        "steps": int(sim.k),
    }


def run_batch(cases: Sequence[NavCase]) -> list[dict[str, Any]]:
    """Run several cases in one task (one worker round trip for many short runs)."""
    return [run_case(c) for c in cases]


def cpu_summary(results: Sequence[dict[str, Any]], wall: float) -> str:
    """One line on where the suite's time went: the runs' CPU seconds (in the workers), how
    many cores that kept busy over ``wall`` seconds, the mean CPU per run that reached the
    goal and per run that did not (a timed-out run simulates the whole time limit), and
    the simulated steps per CPU second."""
    cpu = sum(float(r.get("cpu_time", 0.0)) for r in results)
    steps = sum(int(r.get("steps", 0)) for r in results)
    ok = [float(r.get("cpu_time", 0.0)) for r in results if r["success"]]
    bad = [float(r.get("cpu_time", 0.0)) for r in results if not r["success"]]

    def mean(v: list[float]) -> str:
        return f"{sum(v) / len(v):.2f} s" if v else "-"

    busy = cpu / wall if wall > 0 else math.nan
    rate = steps / cpu if cpu > 0 else math.nan
    return (
        f"run CPU {cpu:.1f} s ({busy:.2f} cores busy); per run: reached {mean(ok)} "
        f"({len(ok)}), not reached {mean(bad)} ({len(bad)}); {steps} steps, "
        f"{rate:.0f} steps per CPU second."
    )


def make_cases(
    suites: Sequence[str],
    *,
    modes: Sequence[str],
    speeds: Sequence[float],
    fixes: Sequence[bool],
    worlds: int,
    seed: int,
    dynamic_seeds: int = DYNAMIC_SEEDS,
    scenario_dir: Path | None = None,
    overrides: Sequence[tuple[str, Any]] = (),
) -> list[NavCase]:
    """Every case of the benchmark (stale mode only applies to the barn suite);
    ``overrides`` ``(node.key, value)`` go into every case."""
    ov = tuple(overrides)
    from planner.sim.dynamic_worlds import KINDS

    out: list[NavCase] = []
    for suite in suites:
        if suite not in SUITES:
            raise ValueError(f"unknown suite {suite!r}; expected one of {', '.join(SUITES)}")
        for mode in modes:
            if mode not in MODES:
                raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
            if mode == "stale" and suite != "barn":
                continue
            for v in speeds:
                for fx in fixes:
                    if suite == "barn":
                        out += [NavCase(suite, mode, v, fx, i, "", seed, ov) for i in range(worlds)]
                    elif suite == "dynamic":
                        out += [
                            NavCase(suite, mode, v, fx, s, kind, 0, ov)
                            for kind in KINDS
                            for s in range(dynamic_seeds)
                        ]
                    else:
                        folder = scenario_dir or Path(__file__).resolve().parents[2] / "maps" / (
                            "scenarios"
                        )
                        out += [
                            NavCase(suite, mode, v, fx, 0, str(f), 0, ov)
                            for f in sorted(folder.glob("*.yaml"))
                        ]
    return out


def summarize(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (suite, mode, max_speed, fixes), in the order first seen."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in results:
        suite = r["suite"] if r["suite"] != "dynamic" else f"dynamic_{r['world']}"
        groups.setdefault((suite, r["mode"], r["max_speed"], r["fixes"]), []).append(r)
    rows = []
    for (suite, mode, v, fx), rs in groups.items():
        n = len(rs)
        times = [r["time"] for r in rs if r["success"]]
        rows.append(
            {
                "suite": suite,
                "mode": mode,
                "max_speed": v,
                "fixes": "on" if fx else "off",
                "worlds": n,
                "success": sum(r["success"] for r in rs) / n,
                "collision": sum(r["collision"] for r in rs) / n,
                "timeout": sum(not r["success"] and not r["collision"] for r in rs) / n,
                "mean_time": (sum(times) / len(times)) if times else None,
                "metric": sum(r["metric"] for r in rs) / n,
                "robot_collisions": sum(r["collision_cause"] == "robot" for r in rs),
            }
        )
    return rows


def auto_batch(n_cases: int, workers: int) -> int:
    """Runs per task: about 32 tasks per worker (a worker that draws the last long task
    leaves the others idle for at most that task's runs; a timed-out run simulates the
    whole 100 s), at most 10 runs per task (fewer round trips for many short runs)."""
    return max(1, min(10, math.ceil(n_cases / (32 * max(1, workers)))))


def execute(
    cases: Sequence[NavCase],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the cases on local processes (``workers``, default all cores) or on the Dask
    cluster at ``scheduler``; returns the results in case order. ``batch`` runs go to a
    worker per task (None: :func:`auto_batch`)."""
    if batch is None:
        batch = auto_batch(len(cases), workers or os.cpu_count() or 1)
    chunks = [list(cases[i : i + batch]) for i in range(0, len(cases), batch)]
    results: list[list[dict[str, Any]] | None] = [None] * len(chunks)
    done = 0
    if scheduler:
        from planner.tuning.execution import _DaskBackend

        dask = _DaskBackend(scheduler)
        try:
            futs = {dask.client.submit(run_batch, c, pure=False): i for i, c in enumerate(chunks)}
            for f in dask.as_completed(futs):
                results[futs[f]] = f.result()
                done += len(chunks[futs[f]])
                if progress:
                    progress(done, len(cases))
        finally:
            dask.close()
    elif (workers or os.cpu_count() or 1) <= 1 or len(chunks) <= 1:
        for i, c in enumerate(chunks):
            results[i] = run_batch(c)
            done += len(c)
            if progress:
                progress(done, len(cases))
    else:
        import concurrent.futures as cf

        from planner.tuning.execution import _LocalBackend

        local = _LocalBackend(min(workers or os.cpu_count() or 1, len(chunks)))
        try:
            lfuts = {local.pool.submit(run_batch, c): i for i, c in enumerate(chunks)}
            for f in cf.as_completed(lfuts):
                results[lfuts[f]] = f.result()
                done += len(chunks[lfuts[f]])
                if progress:
                    progress(done, len(cases))
        finally:
            local.close()
    return [r for chunk in results if chunk is not None for r in chunk]


# ============================================================================ outputs

COLUMNS = (
    "suite",
    "mode",
    "max_speed",
    "fixes",
    "worlds",
    "success",
    "collision",
    "timeout",
    "mean_time",
    "metric",
    "robot_collisions",
)


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if not v.is_integer() or abs(v) < 10 else f"{v:g}"
    return str(v)


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary rows as a fixed-width text table."""
    head = [c if c != "robot_collisions" else "robot_hits" for c in COLUMNS]
    body = [[_cell(r[c]) for c in COLUMNS] for r in rows]
    widths = [
        max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)
    ]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


def format_markdown(rows: Sequence[dict[str, Any]], *, notes: Sequence[str] = ()) -> str:
    """The summary rows as a Markdown table (with notes above it)."""
    out = ["# bench nav", ""]
    out += [f"{n}  " for n in notes]
    out += ["", "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    out += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(out) + "\n"


def plot_png(rows: Sequence[dict[str, Any]]) -> bytes:
    """Success rate and mean metric against the speed cap, one panel per suite, mode and
    fixes setting."""
    from planner.tuning.plotting import ORANGE, Panel, Series, panels_png

    panels = []
    keys: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        keys.setdefault((r["suite"], r["mode"], r["fixes"]), []).append(r)
    for (suite, mode, fx), rs in keys.items():
        rs = sorted(rs, key=lambda r: r["max_speed"])
        panels.append(
            Panel(
                title=f"{suite} / {mode} / fixes {fx}",
                x=[r["max_speed"] for r in rs],
                left=Series("success", [r["success"] for r in rs]),
                right=Series("metric", [r["metric"] for r in rs], color=ORANGE, marker="square"),
                x_title="speed cap (m/s)",
                left_range=(0.0, 1.0),
                right_range=(0.0, 0.5),
            )
        )
    return panels_png(panels, title="bench nav: success and BARN metric by speed cap")


def write_outputs(
    out_dir: Path,
    rows: Sequence[dict[str, Any]],
    runs: Sequence[dict[str, Any]],
    notes: Sequence[str],
) -> dict[str, Path]:
    """``nav.json`` (the summary rows and every run), ``nav.md``, ``nav.png``, atomically."""
    import json

    from planner.fileio import write_bytes_atomic, write_text_atomic

    def clean(v: Any) -> Any:
        return None if isinstance(v, float) and not math.isfinite(v) else v

    out_dir.mkdir(parents=True, exist_ok=True)
    data = {
        "rows": [{k: clean(v) for k, v in r.items()} for r in rows],
        "runs": [{k: clean(v) for k, v in r.items()} for r in runs],
        "notes": list(notes),
    }
    files = {
        "nav.json": write_text_atomic(out_dir / "nav.json", json.dumps(data, indent=1)),
        "nav.md": write_text_atomic(out_dir / "nav.md", format_markdown(rows, notes=notes)),
        "nav.png": write_bytes_atomic(out_dir / "nav.png", plot_png(rows)),
    }
    return files
