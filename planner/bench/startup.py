"""Cold start benchmark: ``hybrid-planner run``'s start-up, in fresh processes.

Each repeat spawns two fresh Python processes (the same interpreter as the caller, so the
same environment and numba cache):

- a *probe* that runs ``run``'s own path up to the first simulated step: build the ``run``
  parser, load the scenario, build the simulator, check the start and goal with one plan,
  one step. It reports its CPU time (``time.process_time``, which counts from the process's
  start: interpreter, imports, cached kernels) and the wall time since the parent spawned it;
- the whole ``run`` command (``python -m planner.cli.main run SCENARIO``), whose CPU time
  (user + system, from ``os.wait4``) and wall time are measured by the parent.

Figures are the median with min and max over the repeats. CPU time is the figure to read on
a shared machine: wall time also counts the waits for a core.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: The probe: ``run``'s path to its first simulated step (see :func:`planner.cli.run.cmd_run`).
_PROBE = """
import json, sys, time
from planner.cli.main import build_parser
from planner.cli.run import check_start_and_goal, load_run_target
build_parser("run")
target = sys.argv[1]
sc = load_run_target(target, None)
sim = sc.make_simulator(seed=sc.params.simulation.seed)
check_start_and_goal(sim, target)
sim.step()
cpu, wall = time.process_time(), time.time()
from planner.kernels import aot_status
k = aot_status()
kernels = {"mode": k["mode"], "reason": k["reason"], "compiled": len(k["used"]),
           "numba_loaded": k["numba_loaded"]}
print(json.dumps({"cpu_s": cpu, "wall_end": wall, "modules": sorted(sys.modules),
                  "kernels": kernels}))
"""

#: Modules ``run`` must never import (the studio, plotting, distributed sweeps, bags, tuning).
NEVER_IMPORTED_BY_RUN: tuple[str, ...] = (
    "viser",
    "matplotlib",
    "dask",
    "distributed",
    "optuna",
    "rosbags",
    "studio",
    "planner.tuning",
)


def _spread(values: Sequence[float]) -> dict[str, float]:
    return {
        "median": statistics.median(values),
        "min": min(values),
        "max": max(values),
    }


def _wait_cpu(cmd: list[str]) -> tuple[float, float, int, bytes]:
    """Run ``cmd`` -> (CPU seconds user + system, wall seconds, exit status, stdout)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    out = proc.stdout.read()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    proc.stdout.close()
    proc.stderr.close()
    if proc.returncode not in (0, 1):  # 1: a run that ended otherwise than reached
        last = err.decode(errors="replace").strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"{' '.join(cmd[:4])} ... failed ({proc.returncode}): {last[0]}")
    return usage.ru_utime + usage.ru_stime, wall, proc.returncode, out


def measure_startup(scenario: Path, *, repeat: int = 5) -> dict[str, Any]:
    """Cold start of ``run`` on ``scenario``, ``repeat`` fresh processes each way.

    Returns ``{"scenario", "repeat", "first_step": {"cpu_s", "wall_s"}, "run": {"cpu_s",
    "wall_s"}, "forbidden_modules"}``: each figure a ``{"median", "min", "max"}`` in seconds;
    ``forbidden_modules`` lists the :data:`NEVER_IMPORTED_BY_RUN` modules the probe had
    loaded (empty when all is well); ``kernels`` says what its kernels ran on (``mode``
    ``aot`` or ``jit`` and why, the number of ``compiled`` (AOT) kernels, ``numba_loaded``;
    see :mod:`planner.kernels`).
    """
    exe = sys.executable
    probe_cpu: list[float] = []
    probe_wall: list[float] = []
    run_cpu: list[float] = []
    run_wall: list[float] = []
    forbidden: set[str] = set()
    kernels: dict[str, Any] = {}
    for _ in range(repeat):
        t0 = time.time()
        _, _, _, out = _wait_cpu([exe, "-c", _PROBE, str(scenario)])
        rec = json.loads(out.decode().strip().splitlines()[-1])
        probe_cpu.append(float(rec["cpu_s"]))
        kernels = rec["kernels"]
        probe_wall.append(float(rec["wall_end"]) - t0)
        forbidden |= {
            m
            for m in rec["modules"]
            if any(m == f or m.startswith(f + ".") for f in NEVER_IMPORTED_BY_RUN)
        }
        cpu, wall, _, _ = _wait_cpu([exe, "-m", "planner.cli.main", "run", str(scenario)])
        run_cpu.append(cpu)
        run_wall.append(wall)
    return {
        "scenario": str(scenario),
        "repeat": repeat,
        "first_step": {"cpu_s": _spread(probe_cpu), "wall_s": _spread(probe_wall)},
        "run": {"cpu_s": _spread(run_cpu), "wall_s": _spread(run_wall)},
        "forbidden_modules": sorted(forbidden),
        "kernels": kernels,
    }
