"""The ``hybrid-planner`` command: :func:`main` builds the parser from the subcommand modules
and runs the chosen one through :func:`planner.cli.common.run_command`.

Subcommands, one module each: ``plan`` (one A* plan on a map), ``run`` (a scenario headless,
optionally repeated), ``params`` (print or check parameter YAML), ``bench astar`` /
``bench sim`` (benchmarks), ``bag analyze``, ``sweep``, ``ros launch``; ``studio`` (the web
app; needs the ``studio`` package and viser) comes through the ``hybrid_planner.commands``
entry point group. Every expected failure prints one ``error: ...`` line and exits with
status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from planner.cli.common import run_command

#: The most runs ``--repeat`` asks for (``run``, ``bench sim``).
MAX_REPEAT = 100_000


#: The built-in subcommands, one module of :mod:`planner.cli` each, in help order.
COMMANDS = ("plan", "run", "params", "bench", "bag", "sweep", "tune", "ros")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``hybrid-planner`` parser with every subcommand (plugins last), or with just the
    built-in subcommand ``only`` (what :func:`main` builds to run it: a command's options
    can import its heavy modules, e.g. ``sweep``'s pull in the tuning package, so ``run``
    does not pay for them)."""
    import importlib

    ap = argparse.ArgumentParser(
        prog="hybrid-planner",
        description="Plan, simulate and tune a hybrid A* + APF navigation stack.",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        if only is None or name == only:
            importlib.import_module(f"planner.cli.{name}").add_cli(sub)
    if only is None:
        _load_plugins(sub)
    return ap


def _command_of(argv: Sequence[str]) -> str | None:
    """The built-in subcommand ``argv`` names (its first word, no option before it), else
    None."""
    if argv and argv[0] in COMMANDS:
        return argv[0]
    return None


def _load_plugins(sub: Any) -> None:
    """Subcommands registered by other packages (the studio registers ``studio``) through the
    ``hybrid_planner.commands`` entry point group, so the headless core never imports them."""
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group="hybrid_planner.commands"), key=lambda e: e.name):
        try:
            register = ep.load()
        except ImportError as exc:
            p = sub.add_parser(ep.name, help=f"(unavailable: {exc})")
            p.set_defaults(func=lambda _a, _e=exc, _n=ep.name: _unavailable(_n, _e))
            continue
        register(sub)


def _unavailable(name: str, exc: Exception) -> int:
    print(f"error: the {name} command cannot load: {exc}", file=sys.stderr)
    return 2


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--start -3.8,-0.4`` work: argparse would read the value as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--start", "--goal") and i + 1 < len(argv) and argv[i + 1][:1] == "-":
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``hybrid-planner ...`` (the console script): parse, run, return the exit status."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(_command_of(raw)).parse_args(_join_negative_values(raw))
    repeat = getattr(args, "repeat", 1)
    if repeat is not None and not 1 <= repeat <= MAX_REPEAT:
        print(f"error: --repeat must be from 1 to {MAX_REPEAT:,}, got {repeat}", file=sys.stderr)
        return 2
    return run_command(args)


__all__ = ["build_parser", "main", "run_command"]

if __name__ == "__main__":
    sys.exit(main())
