"""The ``hybrid-planner studio`` subcommand (registered through an entry point, so the
headless ``planner`` package never imports the studio)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    """Add the ``studio`` subparser to ``hybrid-planner``'s subcommands."""
    s = sub.add_parser("studio", help="serve the web studio (viser)")
    s.add_argument("target", nargs="?", help="map YAML or scenario YAML (default: the house)")
    s.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1; 0.0.0.0 exposes it on the network)",
    )
    s.add_argument("--port", type=int, default=8080)
    s.add_argument("--export-dir", help="also save exports into this folder")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from studio.app import serve

    return int(
        serve(
            args.target,
            host=args.host,
            port=args.port,
            export_dir=Path(args.export_dir) if args.export_dir else None,
        )
    )
