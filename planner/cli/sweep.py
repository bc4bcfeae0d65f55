"""``hybrid-planner sweep SWEEP.yaml``: a parameter sweep over scenarios (local processes or a
Dask cluster); its options and the command itself are :func:`planner.tuning.sweep.add_cli`
and :func:`planner.tuning.sweep.cmd_sweep`."""

from __future__ import annotations

import argparse
from typing import Any


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``sweep`` on the ``hybrid-planner`` subparsers."""
    from planner.tuning.sweep import add_cli as add_sweep_cli

    return add_sweep_cli(subparsers)
