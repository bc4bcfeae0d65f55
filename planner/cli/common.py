"""What every ``hybrid-planner`` subcommand shares: the one error handler (:func:`run_command`),
``--set`` overrides, JSON output and the process start time the ``plan`` summary reports.

Every expected failure becomes one ``error: ...`` line on stderr and exit status 2; Ctrl-C
exits with 130, SIGTERM with 143. Output paths are checked before the work
(:func:`check_outputs`), inputs must be regular files (:func:`check_input`).
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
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


def add_sensor_argument(parser: argparse.ArgumentParser) -> None:
    """``--sensor NAME``: a laser preset (:mod:`planner.config.sensor_presets`), applied
    before ``--set``."""
    from planner.config.sensor_presets import SENSOR_PRESETS

    parser.add_argument(
        "--sensor",
        metavar="NAME",
        help=f"laser preset ({', '.join(SENSOR_PRESETS)}); --set overrides its values",
    )


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    """``--robot NAME``: a robot preset (:mod:`planner.config.robot_presets`: footprint,
    limits, laser mount and its laser), applied before ``--sensor`` and ``--set``."""
    from planner.config.robot_presets import ROBOT_PRESETS

    parser.add_argument(
        "--robot",
        metavar="NAME",
        help=f"robot preset ({', '.join(ROBOT_PRESETS)}); --sensor and --set override it",
    )


PARAMS_HELP = (
    "a parameter YAML (ROS 1 or ROS 2 layout, e.g. the studio's export) applied over the "
    "scenario's parameters (before --set)"
)


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    """``--params FILE``: a parameter YAML, read with :func:`apply_params_file`."""
    parser.add_argument("--params", metavar="FILE", help=PARAMS_HELP)


def apply_params_file(params: Any, path: str | None) -> Any:
    """``params`` with the parameter file ``path`` applied (validated); unchanged for None."""
    if path is None:
        return params
    from planner.config.params import with_values
    from planner.config.yaml_io import overrides_from_file

    try:
        return with_values(params, overrides_from_file(path))
    except ParameterError as exc:
        msg = str(exc)
        raise ParameterError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def add_map_semantics_argument(parser: argparse.ArgumentParser, *, strict: bool = False) -> None:
    """``--map-semantics`` (and ``--strict-map``): which real map loader's rules apply."""
    from planner.world.maps.semantics import DEFAULT_SEMANTICS, SEMANTICS

    parser.add_argument(
        "--map-semantics",
        choices=SEMANTICS,
        default=None,
        help="read map images as this real loader does: ros1 (map_server noetic), "
        f"nav2-humble, nav2-jazzy (>= 1.3.7, kilted, rolling); default {DEFAULT_SEMANTICS} "
        "or the scenario's map_semantics",
    )
    if strict:
        parser.add_argument(
            "--strict-map",
            action="store_true",
            help="refuse a map YAML without a key the real loaders require (image, "
            "resolution, origin, negate, occupied_thresh, free_thresh)",
        )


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
    """Write ``data`` as indented, strictly valid JSON (arrays and ``to_dict`` objects
    included), atomically. Non-finite numbers (an infinite ``min_clearance``: nothing was
    measured) become ``null``."""
    from planner.fileio import write_text_atomic

    text = json.dumps(json_ready(data), indent=2, allow_nan=False)
    write_text_atomic(path, text + "\n")


def json_ready(o: Any) -> Any:
    """``o`` as plain JSON data: arrays and ``to_dict`` objects converted, NaN and infinities
    replaced by None (JSON has no such numbers)."""
    if isinstance(o, bool) or o is None or isinstance(o, str | int):
        return o
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): json_ready(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [json_ready(v) for v in o]
    if hasattr(o, "tolist"):
        return json_ready(o.tolist())
    if hasattr(o, "to_dict"):
        return json_ready(o.to_dict())
    raise TypeError(f"cannot serialise {type(o).__name__}")


def check_outputs(args: argparse.Namespace, *options: str, folder: bool = False) -> None:
    """Refuse the output paths of ``options`` (``"--json"`` reads ``args.json``) that cannot
    be written (empty, a folder, under a file, a read-only place) before the command does
    its work; raises the ``OSError`` that :func:`run_command` reports as
    ``error: TARGET: ...`` (``ValueError`` for an empty path)."""
    from planner.fileio import check_writable

    for option in options:
        target = getattr(args, option.lstrip("-").replace("-", "_"), None)
        if target is None:
            continue
        if not str(target).strip():
            raise ValueError(f"{option} needs a file name, got an empty one")
        check_writable(target, folder=folder)


def int_option(
    value: int | None, option: str, *, minimum: int = 0, maximum: int | None = None
) -> None:
    """Raise ``ValueError("--option must be ...")`` for an integer option outside
    ``[minimum, maximum]``."""
    if value is not None and value < minimum:
        what = "non-negative" if minimum == 0 else f"at least {minimum}"
        raise ValueError(f"{option} must be {what}, got {value}")
    if value is not None and maximum is not None and value > maximum:
        raise ValueError(f"{option} must be at most {maximum:,}, got {value:,}")


#: Input files larger than this are refused before reading (parameter and sweep YAML).
MAX_INPUT_BYTES = 16 * 1024 * 1024


def read_input(path: str, what: str) -> bytes:
    """The bytes of a regular input file of at most :data:`MAX_INPUT_BYTES`; a folder, a
    device (``/dev/zero`` would never end) or a huge file raise ``ValueError`` naming it."""
    check_input(path, what)
    with open(path, "rb") as fh:
        return fh.read(MAX_INPUT_BYTES + 1)


def check_input(path: str, what: str) -> None:
    """Raise ``ValueError`` naming ``path`` unless it is a regular file of at most
    :data:`MAX_INPUT_BYTES` (``FileNotFoundError`` when it does not exist)."""
    import stat

    st = os.stat(path)  # FileNotFoundError: "error: PATH: no such file"
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{path}: is a folder, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: is not a regular file (a device, FIFO or socket), not a {what}")
    if st.st_size > MAX_INPUT_BYTES:
        raise ValueError(f"{path}: {st.st_size:,} bytes is too large for a {what}")


class Terminated(KeyboardInterrupt):
    """SIGTERM during a command: stopped like Ctrl-C (``terminated``, exit status 143)."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated


def run_command(args: argparse.Namespace) -> int:
    """Run a parsed subcommand; its errors become one ``error:`` line and exit status 2,
    Ctrl-C exits with 130 and SIGTERM with 143 (no traceback; outputs are written
    atomically, so none is half-written)."""
    import signal
    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    try:
        return _run(args)
    except Terminated:  # raised between _run's handlers and here
        print("terminated", file=sys.stderr)
        return 143
    finally:
        if main_thread and previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    except (HybridPlannerError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a missing input, an output path that cannot be written
        text = exc.strerror or str(exc)
        if isinstance(exc, FileNotFoundError) and text == os.strerror(errno.ENOENT):
            text = "no such file"
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
