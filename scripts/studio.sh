#!/usr/bin/env bash
# Set up (first run only) and start the studio on the bundled house scenario.
# Extra arguments go to `hybrid-planner studio` (e.g. a map or scenario YAML, --port 8081).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/hybrid-planner studio "$@"
