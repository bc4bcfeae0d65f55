"""Concurrency: 4 threads drive the GUI callbacks (slider values, goals) for ~20 s while the
simulation runs at 10x and two browser tabs (when Chromium is available) watch.

Asserts: nothing is logged at ERROR and no callback traceback is printed, the server keeps
answering HTTP, the render loop keeps ticking, and the final parameters equal the last valid
values sent.
"""

from __future__ import annotations

import http.client
import logging
import os
import random
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.config.params import get_value
from studio.app import Studio

DURATION = float(os.environ.get("STUDIO_STRESS_SECONDS", "20"))
CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]

# (path, valid values) per worker; no cross-field constraints between them
WORKERS: list[list[tuple[str, list[float]]]] = [
    [
        ("apf_local.att_gain", [0.8, 1.2, 1.5, 2.0, 3.0]),
        ("apf_local.rep_gain", [4.0, 8.0, 12.0]),
    ],
    [
        ("astar_global.weight", [1.0, 1.1, 1.5, 2.0]),
        ("astar_global.cost_travel_multiplier", [0.0, 1.0, 2.0, 4.0]),
    ],
    [
        ("inflation_layer.cost_scaling_factor", [5.0, 8.0, 10.0, 15.0]),
        ("apf_local.stuck_time", [1.0, 2.0, 3.0]),
    ],
]
GOAL_WORKER_PARAM = ("simulation.noise_std", [0.0, 0.01, 0.02])


def _http_ok(port: int) -> bool:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        conn.request("GET", "/")
        return conn.getresponse().status == 200
    finally:
        conn.close()


def _open_tabs(url: str) -> tuple[Any, Any, list[Any]] | None:
    """Two real browser tabs, or None when Playwright / Chromium are unavailable."""
    if not CHROMIUM.exists():
        return None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
    pages = []
    for _ in range(2):
        page = browser.new_page(viewport={"width": 800, "height": 560})
        page.goto(url)
        pages.append(page)
    for page in pages:
        page.wait_for_function(
            "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
        )
    return pw, browser, pages


@pytest.mark.stress
def test_concurrent_gui_traffic(
    caplog: pytest.LogCaptureFixture, capfd: pytest.CaptureFixture[str]
) -> None:
    caplog.set_level(logging.ERROR)
    st = Studio(port=0, real_time_factor=10.0)
    st.start()
    tabs = None
    try:
        tabs = _open_tabs(st.url)
        free = st.runner.call(lambda s: np.argwhere(s.costmap.cost == 0)).result(10)
        geo = st.scenario.map.grid.geometry
        last: dict[str, float] = {}  # each worker owns its paths
        errors: list[BaseException] = []
        stop = threading.Event()
        counts = [0] * (len(WORKERS) + 1)

        def set_param(rng: random.Random, path: str, values: list[float]) -> None:
            """The code path of a browser slider change (callbacks run in this thread)."""
            handle = st.panels.params[path].handle
            if rng.random() < 0.1:
                handle.value = 1e6  # invalid: refused, control reverted
                return
            v = rng.choice(values)
            before = handle.value
            handle.value = v
            if before != v:  # a browser sends changes only
                last[path] = v

        def worker(i: int, specs: list[tuple[str, list[float]]]) -> None:
            rng = random.Random(i)
            try:
                while not stop.is_set():
                    set_param(rng, *rng.choice(specs))
                    counts[i] += 1
                    time.sleep(rng.uniform(0.005, 0.03))
            except BaseException as exc:  # pragma: no cover - reported below
                errors.append(exc)

        def goals() -> None:
            rng = random.Random(99)
            try:
                while not stop.is_set():
                    iy, ix = free[rng.randrange(len(free))]
                    xy = geo.grid_to_world(ix, iy)
                    st.request_goal((float(xy[0]), float(xy[1])), final=rng.random() < 0.2)
                    if rng.random() < 0.05:
                        st.handle_click((float(xy[0]), float(xy[1])))
                    if rng.random() < 0.2:
                        set_param(rng, *GOAL_WORKER_PARAM)
                    counts[-1] += 1
                    time.sleep(rng.uniform(0.01, 0.05))
            except BaseException as exc:  # pragma: no cover
                errors.append(exc)

        threads = [threading.Thread(target=worker, args=(i, w)) for i, w in enumerate(WORKERS)]
        threads.append(threading.Thread(target=goals))
        frames0 = st.stats.frames
        t_end = time.monotonic() + DURATION
        for t in threads:
            t.start()
        http_checks = 0
        while time.monotonic() < t_end:
            assert _http_ok(st.port)
            http_checks += 1
            time.sleep(0.5)
        stop.set()
        for t in threads:
            t.join(10)
        assert not errors, errors
        assert all(c > 10 for c in counts), counts
        # drain the command queue, then compare
        st.runner.call(lambda s: None).result(10)
        params = st.runner.params
        for path, v in last.items():
            assert get_value(params, path) == pytest.approx(v), path
        # the controls show the same values
        time.sleep(0.5)
        for path, v in last.items():
            assert st.panels.params[path].handle.value == pytest.approx(v), path
        assert _http_ok(st.port)
        assert http_checks >= DURATION / 1.0
        frames = st.stats.frames - frames0
        # RENDER_HZ is 30; a render loop starved by the traffic (a lock held across it) ticks
        # at 0-2 Hz. 5 Hz leaves room for a machine that is busy with other work too (a CI
        # run beside other jobs measured 8.6 Hz)
        assert frames / DURATION > 5, f"render loop at {frames / DURATION:.1f} Hz"
        assert st.runner.latest().t > 0
        if tabs is not None:
            for page in tabs[2]:
                assert "Connecting..." not in page.inner_text("body")
    finally:
        if tabs is not None:
            pw, browser, _pages = tabs
            browser.close()
            pw.stop()
        st.stop()
    errs = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert not errs, [r.getMessage() for r in errs]
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err
    assert "Task failed" not in out + err
