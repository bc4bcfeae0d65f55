"""``hybrid-planner params [FILE]``: print (or write) the parameter YAML, the defaults or a
file's, with ``--set`` overrides, in the ROS 1 or ROS 2 layout; ``--table`` prints the
Markdown parameter table."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planner.cli.common import add_set_argument, apply_sets, check_outputs, read_input


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``params`` on the ``hybrid-planner`` subparsers."""
    pa: argparse.ArgumentParser = subparsers.add_parser(
        "params", help="print the parameter YAML (defaults or a file + --set)"
    )
    pa.add_argument("file", nargs="?", help="parameter YAML to load (ROS 1 or ROS 2 layout)")
    pa.add_argument("--layout", choices=("ros1", "ros2"), default="ros1")
    add_set_argument(pa)
    pa.add_argument("--out", help="write to this file (atomically) instead of stdout")
    pa.add_argument("--table", action="store_true", help="print the Markdown parameter table")
    pa.set_defaults(func=cmd_params)
    return pa


def cmd_params(args: argparse.Namespace) -> int:
    """Print or write the parameter YAML (or the table)."""
    from planner.config.params import Params, from_yaml, markdown_table, to_yaml

    check_outputs(args, "--out")
    if args.table:
        text = markdown_table() + "\n"
        if args.out:
            from planner.fileio import write_text_atomic

            write_text_atomic(args.out, text)
            print(f"wrote {args.out}")
        else:
            sys.stdout.write(text)
        return 0
    params = Params()
    if args.file:
        params = from_yaml(read_input(args.file, "parameter YAML file"), source=args.file)
    params = apply_sets(params, args.set)
    text = to_yaml(params, layout=args.layout, header="Hybrid Planner Studio parameters")
    if args.out:
        from planner.fileio import write_text_atomic

        write_text_atomic(args.out, text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0
