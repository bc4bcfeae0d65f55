"""``run``'s cold start: what its path imports, and ``bench startup``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planner.bench.startup import _PROBE, NEVER_IMPORTED_BY_RUN
from planner.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
HOUSE = ROOT / "maps" / "scenarios" / "house.yaml"

#: Besides :data:`NEVER_IMPORTED_BY_RUN`: Pillow (the bundled maps are binary PGMs, decoded
#: with numpy) and scipy.linalg (numba's BLAS check finds the module preloaded by ``planner``).
ALSO_ABSENT = ("PIL", "scipy.linalg", "scipy.ndimage", "numpy.f2py")


@pytest.mark.slow
def test_run_path_imports_nothing_it_does_not_use() -> None:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, str(HOUSE)],
        capture_output=True,
        check=True,
        cwd=ROOT,
        timeout=300,
    ).stdout
    rec = json.loads(out.decode().strip().splitlines()[-1])
    modules = set(rec["modules"])
    assert "planner.sim.simulator" in modules  # it did run
    if rec["kernels"]["mode"] == "aot":  # every kernel of the run is compiled ahead of time
        assert rec["kernels"]["compiled"] >= 15
        assert not {"numba", "llvmlite"} & modules, "an AOT run loaded numba"
    else:
        assert "numba" in modules
        assert "scipy.linalg.cython_blas" in modules  # numba's BLAS check still passes
    assert not set(ALSO_ABSENT) & modules, f"run imports {sorted(set(ALSO_ABSENT) & modules)}"
    for name in NEVER_IMPORTED_BY_RUN:
        loaded = sorted(m for m in modules if m == name or m.startswith(name + "."))
        assert not loaded, f"run imports {loaded}"


@pytest.mark.slow
def test_bench_startup(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "startup.json"
    assert main(["bench", "startup", str(HOUSE), "--repeat", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "to first step" in text and "whole run" in text
    res = json.loads(out.read_text())
    assert res["repeat"] == 1 and res["forbidden_modules"] == []
    assert res["kernels"]["mode"] in ("aot", "jit")
    assert "kernels:" in text
    first, whole = res["first_step"], res["run"]
    # the whole command does at least what the probe does, so it takes at least its CPU
    assert 0 < first["cpu_s"]["median"] <= whole["cpu_s"]["median"] * 1.5
    assert first["wall_s"]["median"] > 0 and whole["wall_s"]["median"] > 0


def test_bench_startup_refuses_a_missing_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "startup", "no/such.yaml", "--repeat", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no/such.yaml" in err[0]
