"""``hybrid-planner tune SPEC.yaml``: Bayesian auto-tuning of the parameters over scenario
suites (Optuna; local processes or a Dask cluster); its options and the command itself are
:func:`planner.tuning.tune.add_cli` and :func:`planner.tuning.tune.cmd_tune`."""

from __future__ import annotations

import argparse
from typing import Any


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``tune`` on the ``hybrid-planner`` subparsers."""
    from planner.tuning.tune import add_cli as add_tune_cli

    return add_tune_cli(subparsers)
