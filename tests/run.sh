#!/usr/bin/env bash
# Set up everything the tests need (venv, dev extras, Playwright, Debian's Chromium, ROS 1 with
# RViz, Xvfb and xdotool) and run lint, type checks and the test suite. Usage: bash tests/run.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh dev,bench
bash scripts/setup_ros.sh --rviz   # Debian's ROS 1 core, RViz and .venv-ros for the ROS tests
# The RViz tests (tests/ros/test_rviz.py) run RViz on a private Xvfb display, driven by xdotool.
missing=()
for tool in Xvfb:xvfb xdotool:xdotool; do
    command -v "${tool%%:*}" >/dev/null 2>&1 || missing+=("${tool#*:}")
done
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = "0" ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    else
        sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    fi
fi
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
