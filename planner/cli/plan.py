"""``hybrid-planner plan MAP --start X,Y --goal X,Y``: one A* plan on a map, its summary and
optionally the path as CSV and JSON."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

from planner.cli.common import (
    T0,
    add_map_semantics_argument,
    add_set_argument,
    apply_sets,
    check_outputs,
    write_json,
)


def pose_arg(text: str) -> tuple[float, ...]:
    """``x,y`` or ``x,y,yaw`` (finite numbers) for ``--start`` and ``--goal``."""
    try:
        vals = tuple(float(v) for v in text.replace(" ", "").split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y or x,y,yaw, got {text!r}") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite x,y or x,y,yaw, got {text!r}")
    if any(abs(v) > MAX_COORDINATE for v in vals):
        raise argparse.ArgumentTypeError(
            f"coordinates beyond {MAX_COORDINATE:g} m are not on any map, got {text!r}"
        )
    return vals


#: Larger ``--start`` / ``--goal`` coordinates are refused (1000 km).
MAX_COORDINATE = 1e6


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``plan`` on the ``hybrid-planner`` subparsers."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "plan", help="plan once with A* on a map and print the summary"
    )
    p.add_argument("map", help="ROS map_server YAML")
    p.add_argument("--start", type=pose_arg, required=True, metavar="X,Y")
    p.add_argument("--goal", type=pose_arg, required=True, metavar="X,Y")
    add_set_argument(p)
    add_map_semantics_argument(p, strict=True)
    p.add_argument("--csv", metavar="OUT", help="write the path as CSV (x,y)")
    p.add_argument("--json", metavar="OUT", help="write the plan as JSON")
    p.set_defaults(func=cmd_plan)
    return p


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan, print the summary (with the load, inflate and plan times), write the outputs."""
    from planner.config.params import Params
    from planner.navigation.setup import build_costmap, planner_options
    from planner.planning.astar import GlobalPlanner
    from planner.world.maps import load_map_yaml
    from planner.world.maps.semantics import DEFAULT_SEMANTICS

    check_outputs(args, "--csv", "--json")
    t_start = time.perf_counter()
    params = apply_sets(Params(), args.set)
    loaded = load_map_yaml(
        args.map,
        semantics=args.map_semantics or DEFAULT_SEMANTICS,
        strict=args.strict_map,
    )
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
        f"process start to plan {1e3 * (t_plan - T0):.0f} ms (imports and compiled-code "
        f"cache included)"
    )
    if args.csv:
        from planner.fileio import write_text_atomic

        write_text_atomic(args.csv, plan.to_csv())
        print(f"wrote      {args.csv}")
    if args.json:
        d = plan.to_dict()
        d.update({"map": str(args.map), "start": list(args.start), "goal": list(args.goal)})
        write_json(args.json, d)
        print(f"wrote      {args.json}")
    return 0
