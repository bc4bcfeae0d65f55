#!/usr/bin/env bash
# Set up everything the tests need (venv, dev extras, Playwright, Debian's Chromium) and run
# lint, type checks and the test suite. Usage: bash tests/run.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh dev,bench
bash scripts/setup_ros.sh   # Debian's ROS 1 core and .venv-ros for the ROS node tests
if ! .venv/bin/python -c "import playwright" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet playwright
fi
# Browser end-to-end tests drive Debian's Chromium (never `playwright install`: no downloads).
if [ ! -x /usr/bin/chromium ]; then
    if [ "$(id -u)" = "0" ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    else
        sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    fi
fi
.venv/bin/ruff check planner studio tests scripts ros
.venv/bin/ruff format --check planner studio tests scripts ros
.venv/bin/mypy planner studio
.venv/bin/python scripts/make_maps.py --check
exec .venv/bin/python -m pytest -q "$@"
