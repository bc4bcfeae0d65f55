"""``hybrid-planner bench astar`` (A* speed and exactness against peer path finders, see
:mod:`planner.bench.astar`), ``hybrid-planner bench sim`` (simulation steps per second,
see :mod:`planner.bench.sim`) and ``hybrid-planner bench nav`` (the navigation benchmark,
see :mod:`planner.tuning.navbench`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planner.cli.common import (
    add_robot_argument,
    add_sensor_argument,
    add_set_argument,
    check_input,
    check_outputs,
    int_option,
    write_json,
)

#: The most random start/goal pairs ``--random`` draws.
MAX_RANDOM = 1_000_000
#: ``--peers`` without names runs all of these.
ALL_PEERS = ["heapq", "pyastar2d", "pathfinding", "networkx"]


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``bench`` (with ``bench astar`` and ``bench sim``) on the subparsers."""
    b: argparse.ArgumentParser = subparsers.add_parser("bench", help="benchmarks")
    bsub = b.add_subparsers(dest="bench", required=True)
    ba = bsub.add_parser("astar", help="A* speed and exactness on Moving AI or ROS maps")
    ba.add_argument("--map", required=True, help="Moving AI .map or ROS map YAML")
    ba.add_argument("--scen", help="Moving AI .scen (default: MAP.scen if it exists)")
    ba.add_argument("--limit", type=int, help="use N queries spread evenly over the file")
    ba.add_argument(
        "--peers",
        nargs="*",
        metavar="NAME",
        help="also run these peers (no names: all of heapq, pyastar2d, pathfinding, networkx); "
        "without --peers only ours runs",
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
    ba.add_argument("--seed", type=int, default=0, help="seed of the random pairs (default 0)")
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
    bs.add_argument("--repeat", type=int, default=5, help="timed runs per map (default 5)")
    add_set_argument(bs)
    add_robot_argument(bs)
    add_sensor_argument(bs)
    bs.add_argument("--no-large", action="store_true", help="skip the large tiled map")
    bs.add_argument(
        "--footprint",
        metavar="POLYGON",
        help="also run the scenario with this footprint, e.g. "
        "'[[0.041, 0.105], [-0.105, 0.105], [-0.105, -0.105], [0.041, -0.105]]', "
        "and print its speed relative to the scenario as it is",
    )
    bs.add_argument(
        "--obstacle-layer",
        action="store_true",
        help="also run the scenario with the laser obstacle layer on (its update_frequency "
        "as set, default 5 Hz; --set obstacle_layer.update_frequency=0 for every scan) and "
        "print its real-time factor and speed relative to the layer off",
    )
    bs.add_argument("--json", metavar="OUT")
    bs.set_defaults(func=cmd_bench_sim)
    bl = bsub.add_parser(
        "layer",
        help="world != map: obstacle-layer update per scan, simulator speed with the layer, "
        "mapless and stale-map runs (fix on/off)",
    )
    bl.add_argument("--size", type=int, default=1000, help="map side in cells (default 1000)")
    bl.add_argument("--scans", type=int, default=400, help="timed scans (default 400)")
    bl.add_argument("--repeat", type=int, default=3, help="timed house runs (default 3)")
    bl.add_argument("--worlds", type=int, default=10, help="worlds per kind (default 10)")
    bl.add_argument("--seed", type=int, default=0, help="first world seed (default 0)")
    bl.add_argument("--parts", default="layer,sim,worlds", help="comma list of layer, sim, worlds")
    bl.add_argument("--json", metavar="OUT")
    bl.set_defaults(func=cmd_bench_layer)
    bu = bsub.add_parser(
        "startup", help="cold start of run: fresh processes to the first step, and whole"
    )
    bu.add_argument("scenario", nargs="?", help="scenario YAML (default: the house)")
    bu.add_argument("--repeat", type=int, default=5, help="fresh processes each way (default 5)")
    bu.add_argument("--json", metavar="OUT")
    bu.set_defaults(func=cmd_bench_startup)
    _add_bench_tune(bsub)
    bn = bsub.add_parser(
        "nav", help="navigation benchmark: generated BARN-style, dynamic and real-map suites"
    )
    bn.add_argument(
        "--suite", default="barn", help="comma list of barn, dynamic, scenarios (default barn)"
    )
    bn.add_argument(
        "--modes", default="known,stale,mapless", help="comma list of known, stale, mapless"
    )
    bn.add_argument("--speeds", default="0.5,1.0,2.0", help="speed caps, m/s (comma list)")
    bn.add_argument("--fixes", default="on,off", help="on, off or on,off (this issue's fixes)")
    bn.add_argument("--worlds", type=int, default=300, help="barn worlds (default 300)")
    bn.add_argument("--seed", type=int, default=0, help="suite seed (default 0)")
    bn.add_argument(
        "--dynamic-seeds", type=int, default=20, help="seeds per dynamic behaviour (default 20)"
    )
    bn.add_argument("--workers", type=int, help="local processes (default: all cores)")
    bn.add_argument("--scheduler", help="Dask scheduler tcp://HOST:PORT instead of processes")
    bn.add_argument(
        "--batch",
        type=int,
        default=None,
        help="runs per task (default: about 32 tasks per worker, at most 10 runs each)",
    )
    bn.add_argument(
        "--params", metavar="YAML", help="parameter file applied first (ROS 1 / ROS 2 layout)"
    )
    bn.add_argument("--out", help="folder for nav.json, nav.md and nav.png")
    bn.add_argument("--json", metavar="OUT", help="also write the summary rows here")
    bn.set_defaults(func=cmd_bench_nav)
    return b


def cmd_bench_astar(args: argparse.Namespace) -> int:
    """Run the A* benchmark (ours, plus ``--peers``), print its table, write ``--json``."""
    from planner.bench.astar import format_table, load_bench_problem, run_bench

    int_option(args.limit, "--limit", minimum=1)
    int_option(args.random, "--random", minimum=1, maximum=MAX_RANDOM)
    int_option(args.peer_limit, "--peer-limit", minimum=1)
    int_option(args.seed, "--seed")
    check_outputs(args, "--json")
    scen = args.scen
    if scen is None and str(args.map).endswith(".map") and Path(f"{args.map}.scen").is_file():
        scen = f"{args.map}.scen"
    if scen is not None:
        check_input(scen, "Moving AI .scen file")
    problem = load_bench_problem(
        args.map, scen, limit=args.limit, n_random=args.random, seed=args.seed
    )
    if not problem.queries:
        raise ValueError(f"{scen or args.map}: no queries to run (an empty .scen file?)")
    peers = [] if args.peers is None else (list(args.peers) or list(ALL_PEERS))
    result = run_bench(problem, peers=peers, peer_limit=args.peer_limit, open_list=args.open_list)
    print(format_table(result))
    if args.json:
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def cmd_bench_layer(args: argparse.Namespace) -> int:
    """Run the world != map benchmark (:mod:`planner.bench.world_map`), print it, write
    ``--json``."""
    from planner.bench.world_map import bench_layer, bench_sim, bench_worlds, format_report

    int_option(args.size, "--size", minimum=100, maximum=4000)
    int_option(args.scans, "--scans", minimum=1, maximum=100_000)
    int_option(args.repeat, "--repeat", minimum=1, maximum=100)
    int_option(args.worlds, "--worlds", minimum=1, maximum=1000)
    int_option(args.seed, "--seed")
    check_outputs(args, "--json")
    parts = [p.strip() for p in str(args.parts).split(",") if p.strip()]
    bad = [p for p in parts if p not in ("layer", "sim", "worlds")]
    if bad or not parts:
        raise ValueError(
            f"--parts: expected a comma list of layer, sim, worlds, got {args.parts!r}"
        )
    result: dict[str, Any] = {}
    if "layer" in parts:
        result["layer"] = bench_layer(size=args.size, scans=args.scans, seed=args.seed)
    if "sim" in parts:
        result["sim"] = bench_sim(repeat=args.repeat)
    if "worlds" in parts:
        result["worlds"] = bench_worlds(n=args.worlds, seed=args.seed)
    print(format_report(result))
    print("(one process, one thread; timings depend on the machine's load)")
    if args.json:
        write_json(args.json, result)
    return 0


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """Run the simulation benchmark, print one row per map (whole step, laser alone), write
    ``--json``."""
    from planner.bench.sim import default_scenario_path, run_sim_bench
    from planner.cli.run import load_run_target

    int_option(args.repeat, "--repeat", minimum=1)
    check_outputs(args, "--json")
    sc = load_run_target(
        args.scenario or str(default_scenario_path()), args.set, args.sensor, args.robot
    )
    result = run_sim_bench(
        sc,
        repeat=args.repeat,
        large=not args.no_large,
        footprint=args.footprint,
        obstacle_layer=args.obstacle_layer,
    )
    print(
        f"control loop {result['control_hz']:g} Hz, laser {result['laser_beams']} beams, "
        f"{result['repeat']} timed runs per map: median [min - max], one process, one thread"
    )
    py = result["python"]
    print(f"Python {py['version']} ({py['executable']})")
    for r in result["results"]:
        w = r["whole_step"]
        las = r["laser"]
        sp, rtf = w["steps_per_second"], w["real_time_factor"]
        ls, lrtf = las["scans_per_second"], las["real_time_factor"]
        print(
            f"{r['name']} ({r['map_cells']} cells, {r['steps']} steps, {r['status']}, "
            f"setup {r['setup_s']['median'] * 1e3:.0f} ms)"
        )
        cpu = w["steps_per_cpu_second"]
        lcpu = las["scans_per_cpu_second"]
        print(
            f"  whole step  {sp['median']:>8.0f} steps/s [{sp['min']:.0f} - {sp['max']:.0f}]"
            f"  {rtf['median']:>7.0f}x real time [{rtf['min']:.0f} - {rtf['max']:.0f}]"
            f"  ({cpu['median']:.0f} per CPU second)"
        )
        print(
            f"  laser alone {ls['median']:>8.0f} scans/s [{ls['min']:.0f} - {ls['max']:.0f}]"
            f"  {lrtf['median']:>7.0f}x real time [{lrtf['min']:.0f} - {lrtf['max']:.0f}]"
            f"  ({lcpu['median']:.0f} per CPU second; "
            f"{las['speedup_vs_reference']:.1f}x the cell walk: "
            f"{las['reference_scans_per_second']['median']:.0f} scans/s)"
        )
    if "footprint_speed_ratio" in result:
        print(f"polygon footprint / disc: {result['footprint_speed_ratio']:.2f} x the steps/s")
        cc = result["collision_check"]
        print(
            f"collision check per step: disc {cc['disc_s'] * 1e6:.1f} us, polygon "
            f"{cc['polygon_s'] * 1e6:.1f} us ({cc['polygon_over_disc']:.2f} x, "
            f"{cc['poses']} poses of one run)"
        )
    if "obstacle_layer_speed_ratio" in result:
        print(
            f"obstacle layer on (update_frequency {result['obstacle_layer_update_frequency']:g}"
            f" Hz): {result['obstacle_layer_real_time_factor']:.0f}x real time "
            f"({result['obstacle_layer_real_time_factor_per_cpu_second']:.0f}x per CPU second), "
            f"{result['obstacle_layer_speed_ratio']:.2f} x the steps/s of the layer off "
            f"({result['obstacle_layer_cpu_ratio']:.2f} x per CPU second)"
        )
    if args.json:
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def cmd_bench_startup(args: argparse.Namespace) -> int:
    """Time ``run``'s cold start in fresh processes, print median [min - max], write ``--json``."""
    from planner.bench.sim import default_scenario_path
    from planner.bench.startup import measure_startup

    int_option(args.repeat, "--repeat", minimum=1)
    check_outputs(args, "--json")
    path = Path(args.scenario) if args.scenario else default_scenario_path()
    check_input(str(path), "scenario")
    result = measure_startup(path, repeat=args.repeat)

    def row(label: str, fig: dict[str, Any]) -> str:
        c, w = fig["cpu_s"], fig["wall_s"]
        return (
            f"  {label:<16} CPU {c['median']:.3f} s [{c['min']:.3f} - {c['max']:.3f}]"
            f"  wall {w['median']:.3f} s [{w['min']:.3f} - {w['max']:.3f}]"
        )

    print(f"{path.name}: cold start of run, {args.repeat} fresh processes each, median [min - max]")
    print(row("to first step", result["first_step"]))
    print(row("whole run", result["run"]))
    k = result["kernels"]
    how = f"{k['compiled']} AOT-compiled" if k["mode"] == "aot" else f"JIT ({k['reason']})"
    print(f"  kernels: {how}; numba loaded: {'yes' if k['numba_loaded'] else 'no'}")
    if result["forbidden_modules"]:
        print(f"  imported but never needed by run: {', '.join(result['forbidden_modules'])}")
    if args.json:
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def _add_bench_tune(bsub: Any) -> None:
    """``bench tune``: auto-tuning against a sweep's full grid (planner.tuning.bench_tune)."""
    from planner.tuning.bench_tune import SEED_EXAMPLE, main_bench

    bt = bsub.add_parser("tune", help="auto-tuning against the full grid of a sweep")
    bt.add_argument("sweep", nargs="?", default=str(SEED_EXAMPLE), help="grid sweep YAML")
    bt.add_argument("--out", required=True, metavar="DIR", help="folder for both runs")
    bt.add_argument("--workers", type=int, metavar="N", help="local processes (default: all)")
    bt.add_argument("--fraction", type=float, default=1 / 3, help="run budget (default 1/3)")
    bt.add_argument("--space", choices=["grid", "ranges"], default="grid")
    bt.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    bt.add_argument(
        "--nav", action="store_true", help="tune on bench nav's BARN worlds, score held-out ones"
    )
    bt.add_argument("--trials", type=int, default=12, help="trials with --nav (default 12)")
    bt.add_argument(
        "--worlds", type=int, default=6, help="--nav: worlds to tune on, as many held out"
    )
    bt.add_argument(
        "--suite-seed", type=int, default=1, help="--nav: training suite seed (default 1)"
    )
    bt.add_argument("--mode", choices=["known", "mapless"], default="known", help="--nav")
    bt.add_argument("--speed", type=float, default=0.5, help="--nav: speed cap, m/s")
    bt.add_argument("--nav-space", metavar="YAML", help="--nav: the search space (a tune space)")
    bt.add_argument(
        "--objective",
        choices=["lexicographic", "barn"],
        default="lexicographic",
        help="--nav: what a trial maximises: success rate then time (default), or BARN's metric",
    )
    bt.add_argument("--json", metavar="OUT")
    bt.set_defaults(func=main_bench)


def _csv(text: str, what: str) -> list[str]:
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    if not items:
        raise ValueError(f"{what}: give at least one value")
    return items


def cmd_bench_nav(args: argparse.Namespace) -> int:
    """Run the navigation benchmark, print its table, write the outputs."""
    import sys
    import time

    from planner.tuning.navbench import (
        cpu_summary,
        execute,
        format_table,
        make_cases,
        summarize,
        write_outputs,
    )

    int_option(args.worlds, "--worlds", minimum=1, maximum=100_000)
    int_option(args.dynamic_seeds, "--dynamic-seeds", minimum=1, maximum=10_000)
    if args.batch is not None:
        int_option(args.batch, "--batch", minimum=1, maximum=10_000)
    int_option(args.seed, "--seed")
    if args.workers is not None:
        int_option(args.workers, "--workers", minimum=1, maximum=256)
    check_outputs(args, "--json")
    if args.out:
        check_outputs(argparse.Namespace(out=args.out), "--out", folder=True)
    try:
        speeds = [float(v) for v in _csv(args.speeds, "--speeds")]
    except ValueError:
        raise ValueError(f"--speeds {args.speeds!r}: expected numbers like 0.5,1.0,2.0") from None
    for v in speeds:
        if not 0.01 <= v <= 2.0:
            raise ValueError(f"--speeds: {v:g} m/s is outside 0.01-2.0 (max_speed's bounds)")
    fixes = []
    for f in _csv(args.fixes, "--fixes"):
        if f not in ("on", "off"):
            raise ValueError(f"--fixes {f!r}: expected on, off or on,off")
        fixes.append(f == "on")
    overrides: list[tuple[str, object]] = []
    if args.params:
        from planner.config.yaml_io import overrides_from_file

        overrides = sorted(overrides_from_file(args.params).items())
    cases = make_cases(
        _csv(args.suite, "--suite"),
        modes=_csv(args.modes, "--modes"),
        speeds=speeds,
        fixes=fixes,
        worlds=args.worlds,
        seed=args.seed,
        dynamic_seeds=args.dynamic_seeds,
        overrides=overrides,
    )
    t0 = time.perf_counter()

    def progress(done: int, total: int) -> None:
        el = time.perf_counter() - t0
        print(f"\r{done}/{total} runs, {el:.0f} s", end="", file=sys.stderr, flush=True)

    runs = execute(
        cases, workers=args.workers, scheduler=args.scheduler, batch=args.batch, progress=progress
    )
    wall = time.perf_counter() - t0
    print(file=sys.stderr)
    rows = summarize(runs)
    where = f"Dask {args.scheduler}" if args.scheduler else f"{args.workers or 'all'} workers"
    notes = [
        f"{len(runs)} runs in {wall:.1f} s wall on {where}; suite seed {args.seed}"
        + (f"; parameters from {args.params}." if args.params else "."),
        cpu_summary(runs, wall),
        "success: within 1 m of the goal in 100 s without collision; metric: BARN's "
        "success x OT / clip(T, 2 OT, 8 OT), OT = reference path length / 2 m/s.",
        "timeout: neither reached nor collided (timed out, stuck, no path); robot_hits: "
        "collisions where the robot was moving towards the obstacle.",
    ]
    print(format_table(rows))
    print(notes[0])
    print(notes[1])
    if args.out:
        files = write_outputs(Path(args.out), rows, runs, notes)
        print("wrote " + ", ".join(str(p) for p in files.values()))
    if args.json:
        write_json(args.json, rows)
        print(f"wrote {args.json}")
    return 0
