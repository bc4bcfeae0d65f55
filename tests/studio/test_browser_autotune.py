"""End-to-end: Auto-tune in the Tune tab, in Debian's headless Chromium (Playwright).

Clicks Auto-tune in the browser, watches the trials count and the best so far arrive on the
page with the live history plot, reads the held-out score and clicks Apply best trial.
Skipped when Playwright or /usr/bin/chromium is missing (tests/run.sh installs both).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from planner.config.params import get_value
from studio.app import Studio

sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = Path("/usr/bin/chromium")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]
WALL_GOAL = Path(__file__).resolve().parents[2] / "maps" / "scenarios" / "wall_goal.yaml"


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    st = Studio(WALL_GOAL, port=0, export_dir=tmp_path_factory.mktemp("exports"))
    st.start()
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        context = browser.new_context(viewport={"width": 1024, "height": 900})
        pg = context.new_page()
        pg.goto(studio.url)
        pg.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
        )
        pg.wait_for_function(
            "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
        )
        # the studio's poster (studio.poster) is gone once the scene shows the map
        pg.wait_for_function("() => !document.getElementById('hp-poster')", timeout=60_000)
        pg.evaluate(
            "() => document.querySelectorAll('.mantine-Notification-closeButton')"
            ".forEach((b) => b.click())"
        )
        yield pg
        context.close()
        browser.close()


def test_autotune_from_the_browser(page: Any, studio: Studio) -> None:
    at = studio.autotune
    for path, handle in at.ui["params"].items():
        handle.value = path == "apf_local.att_gain"
    at.ui["trials"].value = 3
    at.ui["repeats"].value = 1
    page.get_by_role("tab", name="Tune").click(force=True)  # the busy page never "settles"
    button = page.get_by_role("button", name="Auto-tune", exact=True)
    button.dispatch_event("click")  # a real click event, without waiting for a still page
    # the click starts a study (on a quiet machine 3 tiny trials may finish before a
    # "running" status could be read off the page: wait for the job, not for that text)
    for _ in range(300):
        if at.job is not None:
            break
        page.wait_for_timeout(100)
    job = at.job
    assert job is not None, "the Auto-tune click started no study"
    # the trials count and the best so far reach the page as trials finish
    page.wait_for_function(
        "() => /[1-3] \\/ 3 trials/.test(document.body.innerText)"
        " && document.body.innerText.includes('best so far')",
        timeout=120_000,
    )
    page.wait_for_function("() => document.body.innerText.includes('Held out')", timeout=120_000)
    assert job.finished.is_set() and job.error is None, job.error
    text = page.evaluate("() => document.body.innerText")
    assert "3 / 3 trials" in text and "current" in text
    # the history plot is drawn (uPlot canvas inside the Auto-tune folder)
    assert page.locator(".uplot").filter(has_text="optimisation history").count() == 1
    res = at.result
    assert res is not None and res.best is not None
    best = dict(res.best.values)["apf_local.att_gain"]
    apply = page.get_by_role("button", name="Apply best trial")
    page.wait_for_function(
        "() => [...document.querySelectorAll('button')].some("
        "b => b.innerText.includes('Apply best trial') && !b.disabled)",
        timeout=10_000,
    )
    apply.dispatch_event("click")
    deadline = 100
    while deadline:
        if get_value(studio.runner.params, "apf_local.att_gain") == pytest.approx(best):
            break
        page.wait_for_timeout(100)
        deadline -= 1
    assert get_value(studio.runner.params, "apf_local.att_gain") == pytest.approx(best)
    page.wait_for_function(
        "() => document.body.innerText.includes('Applied best trial')", timeout=10_000
    )


def test_the_objective_menu_chooses_what_the_study_maximises(page: Any, studio: Studio) -> None:
    """The user picks "BARN metric" in the objective menu and starts a study: the study
    maximises BARN's metric and the status on the page says so."""
    at = studio.autotune
    for path, handle in at.ui["params"].items():
        handle.value = path == "apf_local.att_gain"
    at.ui["trials"].value = 2
    at.ui["repeats"].value = 1
    before = at.job
    page.get_by_role("tab", name="Tune").click(force=True)
    row = page.locator("label:visible", has_text="objective").first.locator(
        "xpath=ancestor::div[3]"
    )
    row.locator("input:not([type=hidden])").first.click(force=True)
    page.get_by_role("option", name="BARN metric", exact=True).click(force=True)
    for _ in range(100):
        if at.ui["objective"].value == "BARN metric":
            break
        page.wait_for_timeout(100)
    assert at.ui["objective"].value == "BARN metric"
    page.get_by_role("button", name="Auto-tune", exact=True).dispatch_event("click")
    for _ in range(300):
        if at.job is not before and at.job is not None:
            break
        page.wait_for_timeout(100)
    job = at.job
    assert job is not None and job is not before, "the Auto-tune click started no study"
    assert job.finished.wait(120) and job.error is None, job.error
    assert at.result is not None and at.result.run.spec.objective.kind == "barn"
    page.wait_for_function(
        "() => document.body.innerText.includes('2 / 2 trials')"
        " && document.body.innerText.includes('(BARN metric; trial')",
        timeout=60_000,
    )
