"""The run log: ``runs.csv``, one row per finished run, appended as runs finish.

Re-running a sweep reads the rows already there (keyed by the run's hash, see
:class:`planner.tuning.spec.RunSpec`), drops a partial last line left by a hard kill, and
appends only the new runs.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.config.params import param_info
from planner.errors import HybridPlannerError
from planner.tuning.spec import RUN_METRICS, Row, Sweep, SweepError, _checked_value

_INT_METRICS = frozenset({"replans", "stuck_events", "collisions"})
_OPTIONAL_METRICS = frozenset({"time_to_goal", "path_length", "path_ratio"})
RUN_COLUMNS_HEAD = ("key", "combo", "scenario", "seed")
RUN_COLUMNS_TAIL = ("status", "success", *RUN_METRICS, "message", "wall_time")


def run_columns(sweep: Sweep) -> list[str]:
    """The columns of runs.csv."""
    return [*RUN_COLUMNS_HEAD, *sweep.swept, *RUN_COLUMNS_TAIL]


def _parse_cell(column: str, text: str) -> Any:
    if column in ("combo", "seed"):
        return int(text)
    if column in ("key", "scenario", "status", "message"):
        return text
    if column == "success":
        if text not in ("True", "False"):
            raise ValueError(text)
        return text == "True"
    if column == "wall_time":
        return float(text)
    if column in RUN_METRICS:
        if text == "":
            if column not in _OPTIONAL_METRICS:
                raise ValueError("missing")
            return None
        return int(text) if column in _INT_METRICS else float(text)
    info = param_info(column)
    return _checked_value(info.path, text)


class RunLog:
    """runs.csv: read finished rows, drop a partial last line, append rows as they come."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows: dict[str, Row] = {}
        self.dropped = 0
        self._load()
        self._fh = open(path, "a", encoding="utf-8", newline="")  # noqa: SIM115
        self._writer = csv.writer(self._fh, lineterminator="\n")
        if self.path.stat().st_size == 0:
            self._writer.writerow(self.columns)
            self._fh.flush()

    def _load(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == 0:
            self.path.write_bytes(b"")
            return
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):  # a hard kill in the middle of a line: drop it
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as fh:
                fh.truncate(cut)
            data = data[:cut]
            self.dropped += 1
        lines = data.decode("utf-8", errors="replace").splitlines()
        if not lines:
            return
        header = next(csv.reader([lines[0]]))
        if header != self.columns:
            raise SweepError(
                f"{self.path} holds runs of another sweep (its columns differ): "
                "choose another --out folder or remove the file"
            )
        for fields in csv.reader(lines[1:]):
            if len(fields) != len(self.columns):
                self.dropped += 1
                continue
            try:
                row = {c: _parse_cell(c, t) for c, t in zip(self.columns, fields, strict=True)}
            except (ValueError, HybridPlannerError):
                self.dropped += 1
                continue
            self.rows.setdefault(row["key"], row)

    def append(self, row: Row) -> None:
        self._writer.writerow([row.get(c) for c in self.columns])
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()
