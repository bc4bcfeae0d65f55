"""``bench tune``: auto-tuning against the full grid of a sweep, in one process.

Runs the sweep's whole grid (:func:`planner.tuning.execution.execute`), then a tuning study
over the same scenarios, repeats, base parameters and parameters (``space="grid"``: each
parameter's grid values as choices, the very space the grid covers; ``"ranges"``: the
interval between its smallest and largest grid value), with the sweep's ``rank_by`` as the
objective (lexicographic-like, no clearance floor: the grid's own ranking) and at most
``fraction`` of the grid's runs. Reports whether the study's best trial is at least as good
as the grid's best under that ranking (same ``rank_by`` order, metric by metric), where it
would rank in the grid's table, and both wall times (same machine, same process).

Example (not run)::

    report = bench_tune(out_dir="/tmp/bench_tune", workers=2)
    print(format_report(report))
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal, TextIO

from planner.tuning.execution import execute
from planner.tuning.spec import Sweep, _fmt_value, describe, load_sweep
from planner.tuning.study import assignment, run_study
from planner.tuning.summary import _rank_key
from planner.tuning.tune_spec import MAX_TRIALS, Dimension, Objective, TuneError, TuneSpec

SEED_EXAMPLE = Path(__file__).resolve().parents[2] / "maps" / "sweeps" / "seed_example.yaml"


def spec_from_sweep(
    sweep: Sweep,
    *,
    space: Literal["grid", "ranges"] = "grid",
    seed: int = 0,
    startup_trials: int = 8,
) -> TuneSpec:
    """A tuning spec over a grid sweep's scenarios, repeats, base parameters and swept
    parameters, ranked like the sweep (no clearance floor)."""
    values: dict[str, list[Any]] = {p: [] for p in sweep.swept}
    for combo in sweep.combos:
        for p, v in combo:
            if v not in values[p]:
                values[p].append(v)
    dims = []
    for p, vals in values.items():
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)
        if space == "ranges" and numeric and len(vals) > 1:
            kind: Literal["int", "float"] = (
                "int" if all(isinstance(v, int) for v in vals) else "float"
            )
            dims.append(Dimension(p, kind, low=float(min(vals)), high=float(max(vals))))
        elif len(vals) > 1:
            dims.append(Dimension(p, "choice", choices=tuple(vals)))
    if not dims:
        raise TuneError(f"{sweep.source}: no swept parameter takes two values")
    shared = {k: v for k, v in sweep._cache.items() if k.startswith("scenario:")}
    tuning = replace(sweep, combos=((),), swept=tuple(d.path for d in dims), _cache=shared)
    return TuneSpec(
        name=f"{sweep.name}-tune",
        tuning=tuning,
        held_out=None,
        space=tuple(dims),
        objective=Objective(kind="rank", rank_by=sweep.rank_by),
        clearance_floor=-math.inf,
        seed=seed,
        startup_trials=startup_trials,
        start_at_reference=False,  # a pure search against the grid: no hint from the defaults
        source=sweep.source,
    )


def bench_tune(
    sweep_path: str | os.PathLike[str] = SEED_EXAMPLE,
    *,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    fraction: float = 1 / 3,
    space: Literal["grid", "ranges"] = "grid",
    seed: int = 0,
    progress: TextIO | None = None,
) -> dict[str, Any]:
    """Run the grid, then the study within ``fraction`` of the grid's runs; returns the
    comparison (see :func:`format_report`)."""
    if not (math.isfinite(fraction) and 0 < fraction <= 1):
        raise TuneError(f"--fraction must be in (0, 1], got {fraction!r}")
    out = Path(out_dir)
    sweep = load_sweep(sweep_path)
    t0 = time.perf_counter()
    grid = execute(sweep, out_dir=out / "grid", workers=workers, progress=progress)
    grid_wall = time.perf_counter() - t0
    if not grid.summary:
        raise TuneError("the grid finished no run")
    spec = spec_from_sweep(sweep, space=space, seed=seed)
    budget = int(grid.total * fraction)
    t1 = time.perf_counter()
    run = run_study(
        spec,
        out_dir=out / f"tune-{space}-seed{seed}",
        trials=MAX_TRIALS,
        workers=workers,
        max_runs=budget,
        progress=progress,
    )
    tune_wall = time.perf_counter() - t1
    rank_by = sweep.rank_by
    best_trial = run.study.best_trial
    best = dict(best_trial.user_attrs["summary"], combo=-1)
    grid_best = grid.summary[0]
    key_t = _rank_key(best, rank_by)[:-1]
    key_g = _rank_key(grid_best, rank_by)[:-1]
    would_rank = 1 + sum(1 for e in grid.summary if _rank_key(e, rank_by)[:-1] < key_t)
    values = assignment(spec.space, best_trial.params)
    in_grid = None
    for e in grid.summary:
        if dict(sweep.combos[int(e["combo"])]) == dict(values):
            in_grid = int(e["rank"])
    states: dict[str, int] = {}
    for tr in run.study.trials:
        states[tr.state.name] = states.get(tr.state.name, 0) + 1
    return {
        "sweep": str(sweep_path),
        "space": space,
        "seed": seed,
        "rank_by": list(rank_by),
        "grid": {
            "combinations": len(sweep.combos),
            "runs": grid.executed,
            "total": grid.total,
            "wall_s": grid_wall,
            "best": _brief(grid_best, rank_by),
            "best_values": describe(sweep.combos[int(grid_best["combo"])]),
        },
        "tune": {
            "budget_runs": budget,
            "runs": run.executed,
            "reused_runs": run.reused,
            "trials": states,
            "wall_s": tune_wall,
            "best_trial": best_trial.number,
            "best": _brief(best, rank_by),
            "best_values": describe(values),
            "grid_rank_of_its_combination": in_grid,
        },
        "at_least_as_good": key_t <= key_g,
        "would_rank": would_rank,
        "runs_ratio": run.executed / grid.total,
    }


def _brief(entry: Mapping[str, Any], rank_by: Any) -> dict[str, Any]:
    keys = ["success_rate", *(k.lstrip("+-") for k in rank_by)]
    return {k: entry.get(k) for k in dict.fromkeys(keys)}


def format_report(r: Mapping[str, Any]) -> str:
    """The comparison as a few lines of text."""
    g, t = r["grid"], r["tune"]

    def metrics(b: Mapping[str, Any]) -> str:
        return ", ".join(f"{k} {_fmt_value(v) if v is not None else '-'}" for k, v in b.items())

    trials = ", ".join(f"{n} {s.lower()}" for s, n in sorted(t["trials"].items()))
    in_grid = t["grid_rank_of_its_combination"]
    lines = [
        f"bench tune: {r['sweep']} (space {r['space']}, seed {r['seed']}; ranked by "
        f"{', '.join(r['rank_by'])})",
        f"grid : {g['combinations']} combinations, {g['total']} runs ({g['runs']} run now) in "
        f"{g['wall_s']:.1f} s; "
        f"best {g['best_values']}: {metrics(g['best'])}",
        f"tune : {t['runs']} runs (budget {t['budget_runs']}; {t['reused_runs']} repeated runs "
        f"reused) in {t['wall_s']:.1f} s, trials: {trials}; best trial {t['best_trial']} "
        f"{t['best_values']}: {metrics(t['best'])}",
        f"tuned best vs grid best: {'at least as good' if r['at_least_as_good'] else 'WORSE'} "
        f"(would rank {r['would_rank']} of {g['combinations'] + 1} in the grid's table"
        + (f"; its combination is the grid's rank {in_grid}" if in_grid is not None else "")
        + f"), with {100 * (r['runs_ratio'] or 0):.0f}% of the grid's runs; wall time ratio "
        f"tune/grid {t['wall_s'] / g['wall_s']:.2f} (one process, shared machine)",
    ]
    return "\n".join(lines) + "\n"


def format_nav_report(r: Mapping[str, Any]) -> str:
    """The bench nav comparison as a few lines of text."""

    def line(label: str, e: Mapping[str, Any]) -> str:
        if not e:
            return f"{label}: -"
        t, c = e.get("time_to_goal_mean"), e.get("min_clearance_mean")
        return (
            f"{label}: success {100 * float(e['success_rate']):.0f}% of {e['runs']}, time "
            f"{'-' if t is None else f'{t:.2f} s'}, clearance {'-' if c is None else f'{c:.3f} m'}"
            f", score {float(e['score']):.4f}"
        )

    w = r["worlds"]
    return (
        "\n".join(
            [
                f"bench tune --nav: {w['tuning']} BARN worlds of suite {w['suite_seed']}"
                f" ({w['mode']}) to tune on, {w['held_out']} held out, "
                f"max_speed {w['max_speed']:g} m/s; {r['trials']} trials, {r['runs']} runs in "
                f"{r['wall_s']:.1f} s; best {r['best']}",
                f"objective (score): {r.get('objective', 'lexicographic')}",
                line("tuning suite, defaults", r["tuning_defaults"]),
                line("held out, defaults    ", r["held_out_defaults"]),
                line("held out, tuned best  ", r["held_out_best"]),
                f"see {r['summary']}",
            ]
        )
        + "\n"
    )


def main_bench(args: Any) -> int:
    """``hybrid-planner bench tune`` (the CLI glue; see :func:`bench_tune`)."""
    import json

    from planner.fileio import write_text_atomic

    if args.nav:
        space = None
        if args.nav_space:
            import yaml

            try:
                space = yaml.safe_load(Path(args.nav_space).read_text())
            except (OSError, yaml.YAMLError) as exc:
                raise TuneError(f"{args.nav_space}: {exc}") from None
            if not isinstance(space, dict):
                raise TuneError(f"{args.nav_space}: expected a mapping of parameter ranges")
            space = space.get("space", space)
        nav = bench_tune_nav(
            out_dir=args.out,
            workers=args.workers,
            trials=args.trials,
            tuning_worlds=args.worlds,
            held_out_worlds=args.worlds,
            seed=args.seed,
            suite_seed=args.suite_seed,
            mode=args.mode,
            max_speed=args.speed,
            space=space,
            objective=args.objective,
            progress=sys.stderr,
        )
        print(format_nav_report(nav), end="")
        if args.json:
            write_text_atomic(args.json, json.dumps(nav, indent=2, default=str) + "\n")
        return 0
    report = bench_tune(
        args.sweep,
        out_dir=args.out,
        workers=args.workers,
        fraction=args.fraction,
        space=args.space,
        seed=args.seed,
        progress=sys.stderr,
    )
    print(format_report(report), end="")
    if args.json:
        write_text_atomic(args.json, json.dumps(report, indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    return 0 if report["at_least_as_good"] else 1


# ============================================================================ a bench nav suite


def export_barn_suite(
    folder: str | os.PathLike[str],
    *,
    suite_seed: int = 0,
    indices: range | list[int],
    mapless: bool = False,
) -> list[Path]:
    """Write BARN-style worlds of ``bench nav``'s generator (:mod:`planner.world.barn`) as
    scenario files (map YAML + PGM + scenario YAML each); returns the scenario paths. The
    map is known, or with ``mapless`` the world only (``map: none``, an all-free map) with
    the obstacle layer on, as ``bench nav``'s mapless mode runs it."""
    import yaml

    from planner.fileio import write_text_atomic
    from planner.world.barn import generate_world
    from planner.world.maps.saver import save_map

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in indices:
        w = generate_world(suite_seed, i)
        save_map(w.grid, out / f"{w.name}_map.yaml")
        kind = "mapless" if mapless else "known map"
        data: dict[str, Any] = {
            "name": w.name,
            "description": f"bench nav's BARN world {i} of suite {suite_seed} ({kind})",
        }
        if mapless:
            data |= {"world": f"{w.name}_map.yaml", "map": "none"}
        else:
            data["map"] = f"{w.name}_map.yaml"
        data |= {
            "start": [float(w.start.x), float(w.start.y), float(w.start.theta)],
            "goal": [float(w.goal[0]), float(w.goal[1])],
            "simulation": {"seed": 0, "mapless_fill": "free"} if mapless else {"seed": 0},
        }
        if mapless:
            data["params"] = {"obstacle_layer": {"use_obstacle_layer": True}}
        paths.append(
            write_text_atomic(out / f"{w.name}.yaml", yaml.safe_dump(data, sort_keys=False))
        )
    return paths


def _nav_objective(objective: str, suite_seed: int, indices: range) -> Any:
    """The tune spec's ``objective`` entry: as named, ``barn`` with the worlds' reference
    path lengths (the generator's, as ``bench nav`` scores them)."""
    if objective != "barn":
        return objective
    from planner.world.barn import generate_world

    refs = {}
    for i in indices:
        w = generate_world(suite_seed, i)
        refs[w.name] = float(w.ref_length)
    return {"barn": {"reference_lengths": refs}}


def bench_tune_nav(
    *,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    tuning_worlds: int = 6,
    held_out_worlds: int = 6,
    trials: int = 12,
    max_speed: float = 0.5,
    seed: int = 0,
    suite_seed: int = 1,
    mode: str = "known",
    space: Mapping[str, Any] | None = None,
    objective: str = "lexicographic",
    progress: TextIO | None = None,
) -> dict[str, Any]:
    """Tune ``space`` (default: the seed's five parameters) on ``tuning_worlds`` BARN worlds
    of ``bench nav``'s generator with suite seed ``suite_seed`` (default 1: training worlds;
    ``bench nav`` tests on suite 0), its speed cap, 1 m goal tolerance and 100 s limit, the
    map ``known`` or ``mapless``; score the best trial and the defaults on
    ``held_out_worlds`` other worlds of the same training suite.

    ``objective``: ``lexicographic`` (success rate, then mean time to goal) or ``barn``
    (BARN's metric, with each world's reference path length: what ``bench nav`` reports)."""
    from planner.tuning.navbench import GOAL_TOLERANCE, TIME_LIMIT
    from planner.tuning.tune import tune
    from planner.tuning.tune_report import candidate_entries
    from planner.tuning.tune_spec import parse_tune

    out = Path(out_dir)
    n = tuning_worlds + held_out_worlds
    if mode not in ("known", "mapless"):
        raise TuneError(f"bench tune --nav: mode must be known or mapless, got {mode!r}")
    if objective not in ("lexicographic", "barn"):
        raise TuneError(
            f"bench tune --nav: objective must be lexicographic or barn, got {objective!r}"
        )
    paths = export_barn_suite(
        out / "worlds", suite_seed=suite_seed, indices=range(n), mapless=mode == "mapless"
    )
    data = {
        "name": "barn_tune",
        "scenarios": [str(p) for p in paths[:tuning_worlds]],
        "held_out": [str(p) for p in paths[tuning_worlds:]],
        "repeats": 1,
        "space": dict(space)
        if space
        else {
            "apf_local.att_gain": {"low": 0.5, "high": 3.0},
            "apf_local.rep_gain": {"low": 2.0, "high": 20.0, "log": True},
            "apf_local.rho0": {"low": 0.25, "high": 0.6},
            "apf_local.lookahead": {"low": 0.4, "high": 1.2},
            "astar_global.weight": {"low": 1.0, "high": 1.5},
        },
        "objective": _nav_objective(objective, suite_seed, range(n)),
        "seed": seed,
        "startup_trials": max(2, trials // 3),
        "base_params": {
            "apf_local": {
                "max_speed": max_speed,
                "max_vel_x": max_speed,
                "xy_goal_tolerance": GOAL_TOLERANCE,
            },
            "simulation": {"time_limit": TIME_LIMIT},
        },
    }
    spec = parse_tune(data, source="bench tune --nav", base_dir=out)
    t0 = time.perf_counter()
    res = tune(spec, out_dir=out / "study", trials=trials, workers=workers, progress=progress)
    wall = time.perf_counter() - t0
    held = (
        candidate_entries(res.held_rows, res.candidates, spec) if res.held_rows is not None else {}
    )
    tuned = candidate_entries(res.tuning_rows, res.candidates[:1], spec)

    def brief(e: Mapping[str, Any] | None) -> dict[str, Any]:
        if e is None:
            return {}
        keys = ("runs", "success_rate", "time_to_goal_mean", "min_clearance_mean", "score")
        return {k: e.get(k) for k in keys}

    return {
        "objective": spec.objective.describe(),
        "worlds": {
            "tuning": tuning_worlds,
            "held_out": held_out_worlds,
            "max_speed": max_speed,
            "suite_seed": suite_seed,
            "mode": mode,
        },
        "trials": trials,
        "runs": res.run.executed,
        "wall_s": wall,
        "best": describe(res.best.values) if res.best is not None else None,
        "tuning_defaults": brief(tuned.get(0)),
        "held_out_defaults": brief(held.get(0)),
        "held_out_best": brief(held.get(1)),
        "summary": str(res.files.get("summary.md", "")),
    }
