#!/usr/bin/env bash
# Create .venv (if needed) and install the project with the given extras.
#   bash scripts/setup.sh            # runtime only
#   bash scripts/setup.sh dev,bench  # plus test tools and benchmark peers
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
if [ ! -x .venv/bin/python ]; then
    # The interpreter: $PYTHON if set, else the fastest CPython >= 3.11 that can make a venv
    # with pip, of python3 on PATH and Debian's /usr/bin/python3. Interpreters of one version
    # differ: a pyenv build without --enable-optimizations runs the control loop's Python
    # (calls, attribute reads, small objects) ~1.6x slower than Debian's, and the whole
    # simulator step ~10 % slower. Each candidate times a short loop of that kind (best of 5).
    PY="${PYTHON:-}"
    if [ -z "$PY" ]; then
        PY="$(
            for cand in python3 /usr/bin/python3; do
                command -v "$cand" >/dev/null 2>&1 || continue
                "$cand" - 2>/dev/null <<'PYEOF' || true
import sys
import time

if sys.implementation.name != "cpython" or sys.version_info < (3, 11):
    raise SystemExit(1)
import ensurepip  # noqa: F401  (the venv needs pip)
import venv  # noqa: F401
from dataclasses import dataclass


@dataclass(frozen=True)
class P:
    x: float
    y: float


def f(a, b, *, c=1.0):
    return a * b + c


def loop():
    t = time.perf_counter()
    s = 0.0
    for i in range(20000):
        p = P(float(i), 2.0)
        s += f(p.x, p.y, c=0.5)
        d = {"a": i, "b": s}
        s += d["a"] * 1e-9
    return time.perf_counter() - t


print(f"{min(loop() for _ in range(5)):.6f} {sys.executable}")
PYEOF
            done | sort -n | head -n 1 | cut -d' ' -f2-
        )"
        [ -n "$PY" ] || PY=python3
        echo "setup: Python $("$PY" -c 'import sys; print(sys.version.split()[0])') ($PY), the fastest found"
    fi
    "$PY" -m venv .venv
    .venv/bin/python -m pip install --quiet --upgrade pip
fi
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
# Skip the install when nothing changed since the last one (pyproject.toml + extras).
stamp=".venv/.installed-$(echo "$extras" | tr ',' '-')"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install --quiet -e "$spec"
    touch "$stamp"
fi
# Ahead-of-time compile the kernels `hybrid-planner run` needs (faster cold start); on any
# failure it prints a note and the kernels JIT-compile on first use as before.
.venv/bin/python scripts/build_kernels.py || echo "note: scripts/build_kernels.py failed; the kernels use numba's JIT"
# Byte-compile the project's own modules, as pip does for installed packages: an editable
# install leaves them as source, and where PYTHONDONTWRITEBYTECODE is set (containers, CI)
# every process would compile all of them again (~0.1 s of a `run` cold start).
.venv/bin/python -m compileall -q planner studio >/dev/null || echo "note: byte-compiling planner/ and studio/ failed; modules compile at import"
