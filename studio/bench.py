"""Studio responsiveness benchmark (a command, not a test).

Measures, server side, on a ~1000 x 1000 cell map (5 x 6 tiled houses, 50 x 48 m):

* goal drag: a gizmo "update" is simulated every 50 ms (20 Hz, like viser's drag events)
  through :meth:`studio.app.Studio.request_goal`; latency = posting the request -> the path
  handle assigned with the new plan (A* on the simulation thread included);
* render loop: frames per second and frame times while the simulation runs at 10x.

Usage::

    python -m studio.bench [--seconds 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from planner.world.mapgen import tiled_house
from planner.world.maps import save_map
from studio.app import Studio


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def _drag(st: Studio, points: list[tuple[float, float]], period: float) -> list[float]:
    """Post drag updates every ``period`` s; latencies (s) of the updates that were planned
    (superseded ones are skipped, as in the studio: latest wins). Also prints A* times."""
    futs = []
    for i, p in enumerate(points):
        futs.append(st.request_goal(p, final=i == len(points) - 1))
        time.sleep(period)
    futs[-1].result(30)
    done = [f.result() for f in futs if f.done() and f.result().ok]
    if done:
        plan = [r.planning_time for r in done]
        print(
            f"  A* planning time median {1e3 * statistics.median(plan):.1f} ms, "
            f"max {1e3 * max(plan):.1f} ms; {len(futs) - len(done)} of {len(futs)} updates "
            "superseded or refused"
        )
    return [r.latency for r in done]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0, help="render-loop measuring time")
    args = ap.parse_args(argv)
    grid = tiled_house(5, 6)
    with tempfile.TemporaryDirectory() as tmp:
        ypath, _ = save_map(grid, Path(tmp) / "big.yaml")
        st = Studio(ypath, port=0, real_time_factor=10.0)
        st.start()
        runner = st.runner
        assert runner is not None
        try:
            g = grid.geometry
            print(f"map {g.width} x {g.height} cells, {g.size_m[0]:.0f} x {g.size_m[1]:.0f} m")
            time.sleep(2.0)  # JIT warm-up, first plan
            snap = runner.latest()
            sx, sy = snap.pose.x, snap.pose.y
            free = runner.call(lambda s: s.planner.is_traversable).result(10)

            def free_points(cx: float, cy: float, r: float, n: int) -> list[tuple[float, float]]:
                out = []
                for k in range(n * 4):
                    a = 2 * np.pi * k / (n * 4)
                    p = (cx + r * np.cos(a) * (1 + 0.3 * np.sin(5 * a)), cy + r * np.sin(a))
                    if bool(free(np.array(p))):
                        out.append(p)
                return out[:n]

            for label, radius in (
                ("local drag (goal ~2 m from the robot)", 2.0),
                ("room drag (goal ~6 m from the robot)", 6.0),
            ):
                pts = free_points(sx, sy, radius, 60)
                lat = _drag(st, pts, 0.05)
                print(
                    f"{label}: {len(lat)} updates, latency median "
                    f"{1e3 * statistics.median(lat):.1f} ms, p95 {1e3 * _pct(lat, 95):.1f} ms, "
                    f"max {1e3 * max(lat):.1f} ms"
                )
            far = (g.origin_x + g.size_m[0] - 3.0, g.origin_y + g.size_m[1] - 3.0)
            pts = free_points(*far, 1.5, 30)
            lat = _drag(st, pts, 0.05)
            if lat:
                print(
                    f"whole-map drag (goal ~60 m away): {len(lat)} updates, latency median "
                    f"{1e3 * statistics.median(lat):.1f} ms, p95 {1e3 * _pct(lat, 95):.1f} ms"
                )
            st.reset().result(10)
            st.play().result(10)
            time.sleep(1.0)
            st.stats.frame_times.clear()
            f0, t0 = st.stats.frames, time.perf_counter()
            time.sleep(args.seconds)
            frames, dt = st.stats.frames - f0, time.perf_counter() - t0
            ft = list(st.stats.frame_times)
            slow = sum(1 for x in ft if x > 1.0 / 30.0)
            print(
                f"render loop with the sim at {runner.real_time_factor:g}x "
                f"({runner.steps_per_second:.0f} sim steps/s): {frames / dt:.1f} frames/s, "
                f"frame time median {1e3 * statistics.median(ft):.2f} ms, "
                f"p95 {1e3 * _pct(ft, 95):.2f} ms, max {1e3 * max(ft):.2f} ms, "
                f"{slow} of {len(ft)} frames over 33 ms"
            )
        finally:
            st.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
