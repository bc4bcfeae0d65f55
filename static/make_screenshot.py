"""Write ``static/studio.png``: the studio on the house scenario, robot mid-run, costmap
overlay and forces on (headless Chromium through Playwright; Debian's /usr/bin/chromium).

Usage::

    python static/make_screenshot.py [--out static/studio.png] [--sim-time 25]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from playwright.sync_api import sync_playwright

from studio.app import Studio  # noqa: TID251 - a studio script, not planner code

HERE = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]


def _pick_step(studio: Studio, sim_time: float | None) -> int:
    """The step to show: ``sim_time``, or mid-run where the repulsive force is strongest."""
    sim = studio.scenario.make_simulator()
    dt = sim.params.local_planner.dt
    if sim_time is not None:
        return int(round(sim_time / dt))
    best, best_k, k = -1.0, 0, 0
    while not sim.done and k < 4000:
        sim.step()
        k += 1
        snap = sim.snapshot
        rep = float(np.hypot(*snap.forces.repulsive))
        if snap.t > 6.0 and rep > best:
            best, best_k = rep, k
    return max(1, min(best_k, k - int(4.0 / dt)))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=HERE / "studio.png")
    ap.add_argument(
        "--sim-time",
        type=float,
        default=None,
        help="simulated time of the picture (default: where the repulsion is strongest)",
    )
    ap.add_argument("--width", type=int, default=1440)
    ap.add_argument("--height", type=int, default=900)
    args = ap.parse_args(argv)

    studio = Studio(port=0, real_time_factor=8.0)
    steps = _pick_step(studio, args.sim_time)
    studio.start()
    try:
        studio.pause().result(10)
        studio.set_view("laser_hits", True)
        studio.set_view("force_field", True)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
            page = browser.new_page(viewport={"width": args.width, "height": args.height})
            page.set_default_timeout(180_000)
            page.goto(studio.url)
            page.wait_for_function(
                "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
            )
            page.wait_for_function(
                "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
            )
            page.wait_for_function("() => !document.getElementById('hp-poster')", timeout=60_000)
            studio.reset().result(10)
            # replay the (deterministic) run exactly to the chosen step, drawing as it goes
            for _ in range(steps // 20):
                studio.runner.step(20).result(10)
                time.sleep(0.02)
            studio.runner.step(steps % 20).result(10)
            time.sleep(1.5)  # let the browser draw the paused state
            page.evaluate(
                "() => document.querySelectorAll('.mantine-Notification-closeButton')"
                ".forEach((b) => b.click())"
            )
            # the canvas settles over a few (software-rendered) frames: wait until it is stable
            prev = b""
            for _ in range(30):
                time.sleep(1.0)
                shot = page.screenshot()
                if shot == prev:
                    break
                prev = shot
            args.out.write_bytes(shot)
            browser.close()
    finally:
        studio.stop()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
