"""What every ``hybrid-planner`` subcommand shares: the one error handler (:func:`run_command`),
``--set`` overrides, JSON output and the process start time the ``plan`` summary reports.

Every expected failure becomes one ``error: ...`` line on stderr and exit status 2; Ctrl-C
exits with 130.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

from planner.errors import HybridPlannerError, ParameterError

#: When the command line started (this module is imported first): ``plan`` reports the time
#: from here to its plan (imports and compiled-code cache included).
T0 = time.perf_counter()

SET_HELP = "override a parameter, e.g. --set apf_local.att_gain=2.0 (repeatable)"


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """``--set SECTION.KEY=VALUE`` (repeatable), read with :func:`apply_sets`."""
    parser.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help=SET_HELP)


def overrides(items: Sequence[str] | None) -> dict[str, str]:
    """``["section.key=value", ...]`` -> ``{section.key: value}``; raises ParameterError."""
    out: dict[str, str] = {}
    for item in items or ():
        if "=" not in item:
            raise ParameterError(f"--set expects section.key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def apply_sets(params: Any, sets: Sequence[str] | None) -> Any:
    """``params`` with the ``--set`` overrides applied (validated)."""
    from planner.config.params import with_values

    return with_values(params, overrides(sets))


def write_json(path: str, data: Any) -> None:
    """Write ``data`` as indented JSON (arrays and ``to_dict`` objects included), atomically."""
    from planner.fileio import write_text_atomic

    write_text_atomic(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    raise TypeError(f"cannot serialise {type(o).__name__}")


def run_command(args: argparse.Namespace) -> int:
    """Run a parsed subcommand; its errors become one ``error:`` line and exit status 2."""
    try:
        return int(args.func(args))
    except (HybridPlannerError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"error: {exc.filename}: no such file", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
