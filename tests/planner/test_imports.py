"""The headless core must import without viser (or any UI package)."""

from __future__ import annotations

import subprocess
import sys


def test_planner_imports_without_viser() -> None:
    code = (
        "import sys, planner, planner.sim, planner.runner, planner.cli, planner.scenario, "
        "planner.bench, planner.simbench\n"
        "bad = [m for m in ('viser', 'studio', 'matplotlib') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
