"""Regenerate the bundled demo maps in ``maps/`` (deterministic; geometry in planner.world.mapgen).

Usage::

    python scripts/make_maps.py            # write maps/<name>.yaml + maps/<name>.pgm
    python scripts/make_maps.py --check    # regenerate into a temp dir, compare with maps/

``--check`` exits with status 1 (listing the files) when maps/ is missing a file or differs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from planner.world.mapgen import build_maps  # noqa: E402
from planner.world.maps import save_map  # noqa: E402

MAPS_DIR = REPO_ROOT / "maps"


def write_maps(folder: Path) -> list[Path]:
    """Write every generated map into ``folder``; return the files written (sorted)."""
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, grid in build_maps().items():
        written.extend(save_map(grid, folder / f"{name}.yaml", image_name=f"{name}.pgm"))
    return sorted(written)


def check_maps(folder: Path = MAPS_DIR) -> list[str]:
    """Names of the files in ``folder`` that are missing or differ from a fresh generation."""
    bad: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for fresh in write_maps(Path(tmp)):
            kept = folder / fresh.name
            if not kept.is_file() or kept.read_bytes() != fresh.read_bytes():
                bad.append(fresh.name)
    return bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="compare with maps/ instead of writing"
    )
    args = parser.parse_args(argv)
    if args.check:
        bad = check_maps()
        if bad:
            print(f"maps/ is out of date: {', '.join(bad)} (run scripts/make_maps.py)")
            return 1
        print("maps/ is up to date")
        return 0
    for path in write_maps(MAPS_DIR):
        print(f"wrote {path.relative_to(REPO_ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
