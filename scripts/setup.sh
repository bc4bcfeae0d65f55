#!/usr/bin/env bash
# Create .venv (if needed) and install the project with the given extras.
#   bash scripts/setup.sh            # runtime only
#   bash scripts/setup.sh dev,bench  # plus test tools and benchmark peers
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
if [ ! -x .venv/bin/python ]; then
    # The interpreter: $PYTHON if set, else python3 on PATH. Builds of one version differ: on
    # this machine Debian's /usr/bin/python3 runs the simulator's step ~8-10 % faster than the
    # pyenv build on PATH (PYTHON=/usr/bin/python3 chooses it; not the default while a studio
    # browser test flakes with it in CI, see the README).
    PY="${PYTHON:-python3}"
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
