"""What a map loader reports: :class:`MapWarning` for problems that do not stop loading,
:class:`planner.errors.MapLoadError` (built here, naming the file) for those that do."""

from __future__ import annotations

from dataclasses import dataclass

from planner.errors import MapLoadError
from planner.fileio import short_repr


@dataclass(frozen=True)
class MapWarning:
    """A non-fatal problem found while loading a map, for the UI to show.

    Codes: ``unknown_as_free``, ``colour_image``, ``origin_yaw``, ``origin_missing``,
    ``resolution``, ``raw_out_of_range``, ``empty_map``, ``all_unknown``.
    """

    code: str
    message: str


def _show(value: object, limit: int = 60) -> str:
    """repr() shortened for error messages (bounded work, whatever the value)."""
    return short_repr(value, limit)


def _fail(src: str, problem: str) -> MapLoadError:
    return MapLoadError(f"{src}: {problem}")
