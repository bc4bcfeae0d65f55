"""The ``hybrid-planner`` command.

Subcommands: ``plan`` (one A* plan on a map), ``run`` (a scenario headless, optionally
repeated), ``params`` (print or check parameter YAML), ``bench astar`` / ``bench sim``
(benchmarks), ``studio`` (the web app; needs the ``studio`` package and viser).
Every expected failure prints one ``error: ...`` line and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.errors import HybridPlannerError, ParameterError

_T0 = time.perf_counter()


def _pair(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.replace(" ", "").split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y or x,y,yaw, got {text!r}") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite x,y or x,y,yaw, got {text!r}")
    return vals


def _overrides(items: Sequence[str] | None) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items or ():
        if "=" not in item:
            raise ParameterError(f"--set expects section.key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _apply_sets(params: Any, sets: Sequence[str] | None) -> Any:
    from planner.config.params import with_values

    return with_values(params, _overrides(sets))


def _write_json(path: str, data: Any) -> None:
    from planner.fileio import write_text_atomic

    write_text_atomic(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    raise TypeError(f"cannot serialise {type(o).__name__}")


def _finite_or_none(v: Any) -> Any:
    return v if not isinstance(v, float) or math.isfinite(v) else None


# ------------------------------------------------------------------------------------ plan


def cmd_plan(args: argparse.Namespace) -> int:
    from planner.config.params import Params
    from planner.planning.astar import GlobalPlanner
    from planner.sim.simulator import build_costmap, planner_options
    from planner.world.maps import load_map_yaml

    t_start = time.perf_counter()
    params = _apply_sets(Params(), args.set)
    loaded = load_map_yaml(args.map)
    t_load = time.perf_counter()
    costmap = build_costmap(loaded.grid, params)
    t_inflate = time.perf_counter()
    planner = GlobalPlanner(costmap, planner_options(params))
    plan = planner.create_plan(args.start, args.goal)
    t_plan = time.perf_counter()
    g = loaded.grid
    for w in loaded.warnings:
        print(f"warning: {w.message}", file=sys.stderr)
    print(f"map        {args.map}: {g.width} x {g.height} cells at {g.resolution:g} m")
    print(f"start      ({args.start[0]:.3f}, {args.start[1]:.3f})")
    print(
        f"goal       ({args.goal[0]:.3f}, {args.goal[1]:.3f})"
        + ("  (adjusted to the nearest free cell)" if plan.goal_adjusted else "")
    )
    print(f"length     {plan.length:.3f} m over {len(plan.path)} points")
    print(f"cost       {plan.cost:.3f}")
    print(f"expansions {plan.expansions}")
    print(
        f"time       load {1e3 * (t_load - t_start):.1f} ms, inflate "
        f"{1e3 * (t_inflate - t_load):.1f} ms, plan {1e3 * (t_plan - t_inflate):.1f} ms; "
        f"process start to plan {1e3 * (t_plan - _T0):.0f} ms (imports and compiled-code "
        f"cache included)"
    )
    if args.csv:
        from planner.fileio import write_text_atomic

        write_text_atomic(args.csv, plan.to_csv())
        print(f"wrote      {args.csv}")
    if args.json:
        d = plan.to_dict()
        d.update({"map": str(args.map), "start": list(args.start), "goal": list(args.goal)})
        _write_json(args.json, d)
        print(f"wrote      {args.json}")
    return 0


# ------------------------------------------------------------------------------------ run


def _load_run_target(target: str, sets: Sequence[str] | None) -> Any:
    from planner.sim.scenario import load_scenario, scenario_for_map

    p = Path(target)
    text = p.read_text(encoding="utf-8", errors="replace")[:4096] if p.is_file() else ""
    sc = scenario_for_map(p) if "image:" in text and "goal:" not in text else load_scenario(p)
    if sets:
        sc = sc.with_changes(params=_apply_sets(sc.params, sets))
    return sc


def cmd_run(args: argparse.Namespace) -> int:
    from planner.sim.metrics import aggregate

    sc = _load_run_target(args.scenario, args.set)
    runs = []
    base_seed = sc.params.simulation.seed
    for i in range(args.repeat):
        sim = sc.make_simulator(seed=base_seed + i)
        if args.bag and i == 0:
            from planner.bag.record import record_options, record_run

            m = record_run(sim, args.bag, **record_options(args))
        else:
            m = sim.run()
        runs.append(m)
        msg = f" ({sim.message})" if sim.message and m.status != "reached" else ""
        print(
            f"run {i + 1}/{args.repeat} seed {base_seed + i}: {m.status}{msg}; "
            f"time {_fmt(m.time_to_goal, 's')}, distance {m.distance:.2f} m, "
            f"path {_fmt(m.path_length, 'm')}, min clearance {m.min_clearance:.3f} m, "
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
        _write_json(args.json, out)
    return 0 if all(r.success for r in runs) else 1


def _fmt(v: Any, unit: str) -> str:
    if v is None:
        return "-"
    return f"{float(v):.2f}{(' ' + unit) if unit else ''}"


# ------------------------------------------------------------------------------------ params


def cmd_params(args: argparse.Namespace) -> int:
    from planner.config.params import Params, from_yaml, markdown_table, to_yaml

    if args.table:
        print(markdown_table())
        return 0
    params = Params()
    if args.file:
        params = from_yaml(Path(args.file).read_bytes(), source=args.file)
    params = _apply_sets(params, args.set)
    text = to_yaml(params, layout=args.layout, header="Hybrid Planner Studio parameters")
    if args.out:
        from planner.fileio import write_text_atomic

        write_text_atomic(args.out, text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


# ------------------------------------------------------------------------------------ bench


def cmd_bench_astar(args: argparse.Namespace) -> int:
    from planner.bench.astar import format_table, load_bench_problem, run_bench

    scen = args.scen
    if scen is None and str(args.map).endswith(".map") and Path(f"{args.map}.scen").is_file():
        scen = f"{args.map}.scen"
    problem = load_bench_problem(
        args.map, scen, limit=args.limit, n_random=args.random, seed=args.seed
    )
    peers = args.peers
    if peers is not None and len(peers) == 0:
        peers = ["heapq", "pyastar2d", "pathfinding", "networkx"]
    result = run_bench(problem, peers=peers, peer_limit=args.peer_limit, open_list=args.open_list)
    print(format_table(result))
    if args.json:
        _write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def cmd_bench_sim(args: argparse.Namespace) -> int:
    from planner.bench.sim import run_sim_bench

    result = run_sim_bench(args.scenario, repeat=args.repeat, large=not args.no_large)
    print(f"control loop {result['control_hz']:g} Hz, laser {result['laser_beams']} beams")
    print(f"{'map':<18} {'cells':>8} {'steps':>7} {'wall s':>8} {'steps/s':>9} {'x real time':>12}")
    for r in result["results"]:  # type: ignore[attr-defined]
        print(
            f"{r['name']:<18} {r['map_cells']:>8} {r['steps']:>7} {r['wall_time']:>8.2f} "
            f"{r['steps_per_second']:>9.0f} {r['real_time_factor']:>12.1f}  ({r['status']})"
        )
    if args.json:
        _write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


# ------------------------------------------------------------------------------------ main


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="hybrid-planner",
        description="Plan, simulate and tune a hybrid A* + APF navigation stack.",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    set_help = "override a parameter, e.g. --set local_planner.att_gain=2.0 (repeatable)"

    p = sub.add_parser("plan", help="plan once with A* on a map and print the summary")
    p.add_argument("map", help="ROS map_server YAML")
    p.add_argument("--start", type=_pair, required=True, metavar="X,Y")
    p.add_argument("--goal", type=_pair, required=True, metavar="X,Y")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help=set_help)
    p.add_argument("--csv", metavar="OUT", help="write the path as CSV (x,y)")
    p.add_argument("--json", metavar="OUT", help="write the plan as JSON")
    p.set_defaults(func=cmd_plan)

    r = sub.add_parser("run", help="run a scenario headless and print its metrics")
    r.add_argument("scenario", help="scenario YAML (or a map YAML: automatic start/goal)")
    r.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help=set_help)
    r.add_argument("--repeat", type=int, default=1, help="runs with seeds seed, seed+1, ...")
    r.add_argument("--json", metavar="OUT", help="write the metrics as JSON")
    from planner.bag.record import add_cli as add_bag_cli
    from planner.bag.record import add_record_arguments

    add_record_arguments(r)
    r.set_defaults(func=cmd_run)

    pa = sub.add_parser("params", help="print the parameter YAML (defaults or a file + --set)")
    pa.add_argument("file", nargs="?", help="parameter YAML to load (ROS 1 or ROS 2 layout)")
    pa.add_argument("--layout", choices=("ros1", "ros2"), default="ros1")
    pa.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help=set_help)
    pa.add_argument("--out", help="write to this file (atomically) instead of stdout")
    pa.add_argument("--table", action="store_true", help="print the Markdown parameter table")
    pa.set_defaults(func=cmd_params)

    b = sub.add_parser("bench", help="benchmarks")
    bsub = b.add_subparsers(dest="bench", required=True)
    ba = bsub.add_parser("astar", help="A* speed and exactness on Moving AI or ROS maps")
    ba.add_argument("--map", required=True, help="Moving AI .map or ROS map YAML")
    ba.add_argument("--scen", help="Moving AI .scen (default: MAP.scen if it exists)")
    ba.add_argument("--limit", type=int, help="use N queries spread evenly over the file")
    ba.add_argument(
        "--peers",
        nargs="*",
        metavar="NAME",
        help="also run these peers (no names: all of heapq, pyastar2d, pathfinding, networkx)",
    )
    ba.add_argument(
        "--peer-limit",
        type=int,
        default=50,
        help="queries for the slow pure-Python peers (default 50)",
    )
    ba.add_argument(
        "--random", type=int, default=100, help="random start/goal pairs on a ROS map (default 100)"
    )
    ba.add_argument("--seed", type=int, default=0)
    ba.add_argument(
        "--open-list",
        choices=["auto", "radix", "binary"],
        default="auto",
        help="our planner's open list (default auto: the radix heap for these searches)",
    )
    ba.add_argument("--json", metavar="OUT")
    ba.set_defaults(func=cmd_bench_astar)
    bs = bsub.add_parser("sim", help="simulation steps per second and real-time factor")
    bs.add_argument("scenario", nargs="?", help="scenario YAML (default: the house)")
    bs.add_argument("--repeat", type=int, default=3)
    bs.add_argument("--no-large", action="store_true", help="skip the large tiled map")
    bs.add_argument("--json", metavar="OUT")
    bs.set_defaults(func=cmd_bench_sim)

    add_bag_cli(sub)
    from planner.tuning.sweep import add_cli as add_sweep_cli

    add_sweep_cli(sub)
    from planner.ros1.launch import add_cli as add_ros_cli

    add_ros_cli(sub)
    _load_plugins(sub)
    return ap


def _load_plugins(sub: Any) -> None:
    """Subcommands registered by other packages (the studio registers ``studio``) through the
    ``hybrid_planner.commands`` entry point group, so the headless core never imports them."""
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group="hybrid_planner.commands"), key=lambda e: e.name):
        try:
            register = ep.load()
        except ImportError as exc:
            p = sub.add_parser(ep.name, help=f"(unavailable: {exc})")
            p.set_defaults(func=lambda _a, _e=exc, _n=ep.name: _unavailable(_n, _e))
            continue
        register(sub)


def _unavailable(name: str, exc: Exception) -> int:
    print(f"error: the {name} command cannot load: {exc}", file=sys.stderr)
    return 2


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--start -3.8,-0.4`` work: argparse would read the value as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--start", "--goal") and i + 1 < len(argv) and argv[i + 1][:1] == "-":
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(_join_negative_values(raw))
    if getattr(args, "repeat", 1) is not None and getattr(args, "repeat", 1) < 1:
        print("error: --repeat must be at least 1", file=sys.stderr)
        return 2
    return run_command(args)


def run_command(args: argparse.Namespace) -> int:
    """Run a parsed subcommand; its errors become one ``error:`` line and exit status 2."""
    try:
        return int(args.func(args))
    except (HybridPlannerError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"error: {exc.filename}: no such file", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
