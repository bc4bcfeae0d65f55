"""``hybrid-planner run SCENARIO``: a scenario (or a bare map) headless, optionally repeated
with seeds seed, seed+1, ... and recorded to a rosbag; prints and writes the metrics.

Exit status 0 when every run reached the goal, 1 when a run ended otherwise (stuck, timeout,
collision, or no path found on the way), 2 for an error: an input that cannot run, including
a start or goal outside the map or inside a wall (checked with one plan on the static map
before anything is simulated, see :func:`check_start_and_goal`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.cli.bag import add_record_arguments, record_options
from planner.cli.common import (
    add_map_semantics_argument,
    add_params_argument,
    add_robot_argument,
    add_sensor_argument,
    add_set_argument,
    apply_params_file,
    apply_sets,
    check_outputs,
    write_json,
)
from planner.errors import ParameterError


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``run`` on the ``hybrid-planner`` subparsers."""
    r: argparse.ArgumentParser = subparsers.add_parser(
        "run", help="run a scenario headless and print its metrics"
    )
    r.add_argument(
        "scenario",
        help="scenario YAML, session zip (the studio's Export session) or a map YAML "
        "(automatic start/goal)",
    )
    add_params_argument(r)
    add_set_argument(r)
    add_robot_argument(r)
    add_sensor_argument(r)
    add_map_semantics_argument(r)
    r.add_argument("--repeat", type=int, default=1, help="runs with seeds seed, seed+1, ...")
    r.add_argument("--json", metavar="OUT", help="write the metrics as JSON")
    add_record_arguments(r)
    r.set_defaults(func=cmd_run)
    return r


def load_run_target(
    target: str,
    sets: Sequence[str] | None,
    sensor: str | None = None,
    robot: str | None = None,
    params_file: str | None = None,
    map_semantics: str | None = None,
) -> Any:
    """The scenario at ``target`` (a session zip, a scenario YAML, or a map YAML with an
    automatic start and goal; ``--map-semantics`` reads its maps as that loader does), with
    the ``--robot`` preset, the ``--sensor`` preset, then the ``--params`` file, then the
    ``--set`` overrides."""
    from planner.sim.scenario import load_target
    from planner.sim.session import is_session_path, load_any

    # a map or a scenario by its parsed keys, not its text
    if map_semantics is not None and not is_session_path(target):
        sc = load_target(Path(target), map_semantics=map_semantics)
    else:
        sc = load_any(Path(target))
    if robot is not None:
        from planner.config.params import with_values
        from planner.config.robot_presets import robot_preset_values

        values = robot_preset_values(robot)
        check = not (sensor or sets or params_file)
        sc = sc.with_changes(params=with_values(sc.params, values, check=check))
    if sensor is not None:
        from planner.config.sensor_presets import apply_sensor_preset

        sc = sc.with_changes(params=apply_sensor_preset(sc.params, sensor))
    if params_file is not None:
        sc = sc.with_changes(params=apply_params_file(sc.params, params_file))
    if sets:
        sc = sc.with_changes(params=apply_sets(sc.params, sets))
    return sc


def cmd_run(args: argparse.Namespace) -> int:
    """Run ``--repeat`` times, print one line per run (and the aggregate), write ``--json``."""
    from planner.sim.metrics import aggregate

    check_outputs(args, "--json")
    sc = load_run_target(
        args.scenario,
        args.set,
        args.sensor,
        args.robot,
        getattr(args, "params", None),
        getattr(args, "map_semantics", None),
    )
    runs = []
    base_seed = sc.params.simulation.seed
    seed_max = 2**31 - 1  # simulation.seed's bound in the parameter tree
    if base_seed + args.repeat - 1 > seed_max:
        raise ParameterError(
            f"--repeat {args.repeat} from simulation.seed {base_seed} would use seeds above "
            f"{seed_max:,}: lower simulation.seed or --repeat"
        )
    for i in range(args.repeat):
        sim = sc.make_simulator(seed=base_seed + i)
        if i == 0:
            check_start_and_goal(sim, args.scenario)
        if args.bag and i == 0:
            from planner.bag.record import record_run

            m = record_run(sim, args.bag, **record_options(args))
        else:
            m = sim.run()
        runs.append(m)
        msg = f" ({sim.message})" if sim.message and m.status != "reached" else ""
        print(
            f"run {i + 1}/{args.repeat} seed {base_seed + i}: {m.status}{msg}; "
            f"time {_time_to_goal(m)}, distance {m.distance:.2f} m, "
            f"path {_fmt(m.path_length, 'm')}, min clearance {_clearance(m.min_clearance)}, "
            f"replans {m.replans}, stuck {m.stuck_events}, oscillation {m.oscillation:.2f}/m"
        )
    agg = aggregate(runs)
    if args.repeat > 1:
        print(
            f"aggregate over {args.repeat} runs: success rate {agg['success_rate']:.2f}, "
            f"mean time {_fmt(agg['time_to_goal_mean'], 's')}, mean distance "
            f"{_fmt(agg['distance_mean'], 'm')}, mean min clearance "
            f"{_fmt(agg['min_clearance_mean'], 'm')}, mean replans {_fmt(agg['replans_mean'], '')}"
        )
    if args.json:
        first = runs[0]
        out: dict[str, Any] = {
            "scenario": sc.name,
            "status": first.status,
            "time_to_goal": first.time_to_goal,
            "distance": first.distance,
            "path_length": first.path_length,
            "min_clearance": _finite_or_none(first.min_clearance),
            "replans": first.replans,
            "stuck_events": first.stuck_events,
            "collisions": first.collisions,
            "oscillation": first.oscillation,
            "mean_abs_dw": first.mean_abs_dw,
            "runs": [r.to_dict() for r in runs],
        }
        if args.repeat > 1:
            out["aggregate"] = agg
        write_json(args.json, out)
    return 0 if all(r.success for r in runs) else 1


def check_start_and_goal(sim: Any, source: str) -> None:
    """Raise :class:`~planner.errors.ScenarioError` when the scenario's start or goal is
    outside the map or inside a wall (one A* plan on the static map, the planner the run
    uses): an input error, not a run outcome. A goal that is only unreachable stays a run
    outcome (``no_path``, exit status 1)."""
    from planner.errors import (
        GoalOccupied,
        GoalOutsideMapBounds,
        ScenarioError,
        StartOccupied,
        StartOutsideMapBounds,
    )

    try:
        sim.planner.create_plan(sim.start, sim.goal)
    except (StartOutsideMapBounds, GoalOutsideMapBounds, StartOccupied, GoalOccupied) as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    except Exception:  # noqa: BLE001 - anything else is the run's to report
        return


def _time_to_goal(m: Any) -> str:
    """``12.34 s`` when reached, else ``not reached, 2.10 m short``."""
    if m.time_to_goal is not None:
        return _fmt(m.time_to_goal, "s")
    if m.goal_distance is None:
        return "not reached"
    return f"not reached, {m.goal_distance:.2f} m short"


def _fmt(v: Any, unit: str) -> str:
    if v is None:
        return "-"
    return f"{float(v):.2f}{(' ' + unit) if unit else ''}"


def _clearance(v: float) -> str:
    return f"{v:.3f} m" if math.isfinite(v) else "- (no obstacle)"


def _finite_or_none(v: Any) -> Any:
    return v if not isinstance(v, float) or math.isfinite(v) else None
