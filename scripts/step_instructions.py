"""Instructions per simulator step on a scenario (default: the house), counted by valgrind.

Wall-clock speed on a shared machine moves by 1.7x between its fast and slow states, so a
change of a few per cent cannot be read from ``hybrid-planner bench sim``. The number of
machine instructions a step executes does not move with the machine: this script runs the
scenario under ``valgrind --tool=callgrind`` twice, once with one run and once with
``1 + repeat`` runs (the first run of each loads the compiled kernels and builds the
caches), and reports the difference per step, so imports and the first run cancel out. Needs
valgrind (``apt-get install valgrind``); a run takes about a minute.

Usage::

    .venv/bin/python scripts/step_instructions.py [scenario.yaml] [--repeat 2] [--jit]

The kernels run as ``hybrid-planner run`` runs them (the ahead-of-time build, its argument
checks in Python); ``--jit`` runs them on numba's dispatchers instead, as ``bench sim`` and
the sweep workers do (:func:`planner.kernels.prefer_jit`).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_RUNS = """
import sys
import planner.kernels
from planner.sim.scenario import load_scenario
if sys.argv[3] == "jit":
    planner.kernels.prefer_jit()
sc = load_scenario(sys.argv[1])
for _ in range(int(sys.argv[2])):
    sim = sc.make_simulator()
    sim.run()
print("steps", sim.k)
"""


def _instructions(scenario: Path, runs: int, mode: str) -> tuple[int, int]:
    # one hash seed; one BLAS thread (an idle OpenBLAS worker polls, counted by the clock)
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1")
    res = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         sys.executable, "-c", _RUNS, str(scenario), str(runs), mode],
        capture_output=True, text=True, cwd=ROOT, env=env, check=False,
    )  # fmt: skip
    refs = re.search(r"refs:\s+([\d,]+)", res.stderr)
    steps = re.search(r"steps (\d+)", res.stdout)
    if res.returncode != 0 or refs is None or steps is None:
        raise SystemExit(f"step_instructions: valgrind run failed: {res.stderr.strip()[-400:]}")
    return int(refs.group(1).replace(",", "")), int(steps.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "maps/scenarios/house.yaml"))
    ap.add_argument("--repeat", type=int, default=2, help="timed runs (default 2)")
    ap.add_argument(
        "--jit", action="store_true", help="the kernels on numba's dispatchers (as bench sim)"
    )
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("step_instructions: valgrind is not installed (apt-get install valgrind)")
    if args.repeat < 1:
        raise SystemExit("step_instructions: --repeat must be >= 1")
    scenario = Path(args.scenario)
    if not scenario.is_file():
        raise SystemExit(f"step_instructions: no scenario file {scenario}")
    mode = "jit" if args.jit else "aot"
    one, steps = _instructions(scenario, 1, mode)
    more, _ = _instructions(scenario, 1 + args.repeat, mode)
    per_step = (more - one) / args.repeat / steps
    print(
        f"{scenario.stem}: {per_step:,.0f} instructions per step ({steps} steps a run, "
        f"kernels {'on the JIT' if args.jit else 'ahead of time'})"
    )


if __name__ == "__main__":
    main()
