"""Parameter sweeps: many headless runs over a grid (or a random sample) of parameters.

A sweep runs every parameter combination on every scenario, ``repeats`` times with different
seeds (laser noise and dynamic obstacles make runs differ), in parallel on local processes or
on a Dask distributed cluster, and ranks the combinations.

Sweep file (YAML; scenario paths are relative to the sweep file)::

    name: seed_example                  # optional; default: the file's stem
    description: ...                    # optional
    scenarios: [../scenarios/house.yaml, ../scenarios/u_trap.yaml]
    repeats: 2                          # seeds: the scenario's seed + 0 .. repeats-1
    grid:                               # full factorial, the last key varies fastest
      local_planner.att_gain: [1.0, 1.5, 2.0]   # section.name ...
      rep_gain: [4.0, 8.0]                      # ... or a bare name if it is unique
    # or, instead of grid, a uniform random sample (reproducible by its seed):
    # sample: {n: 20, seed: 0, ranges: {att_gain: [0.5, 3.0], lookahead: [0.3, 1.0]}}
    rank_by: [-success_rate, -min_clearance_mean, time_to_goal_mean]
    base_params:                        # optional, the exported parameter YAML layout
      apf_local: {max_speed: 0.25}      # (ROS 1 or ROS 2), applied to every run

* ``grid`` values are lists (a scalar is a one-value list); each value is converted and
  checked against the parameter's type and bounds. ``sample`` draws ``n`` combinations,
  uniform in each ``[low, high]`` (numeric parameters only; integers rounded, floats kept to
  6 significant digits). ``simulation.seed`` cannot be swept: use ``repeats``.
* A run's parameters are: the scenario's parameters (with its seed and time limit), then
  ``base_params``, then the combination. Every combination is validated on every scenario
  (cross-field rules included) when the sweep loads; errors name the combination.
* ``rank_by`` orders the combinations by summary metrics, first key first. A leading ``-``
  sorts descending (larger is better), no prefix or ``+`` ascending (smaller is better);
  combinations where a metric is undefined (e.g. no run reached the goal, so there is no
  mean time) sort last for that key. Metrics: ``success_rate``, ``runs``,
  ``min_clearance_min`` and ``<m>_mean`` / ``<m>_std`` for each run metric ``<m>`` of
  :class:`planner.sim.metrics.RunMetrics` (``time_to_goal``, ``distance``, ``path_length``,
  ``path_ratio``, ``min_clearance``, ``replans``, ``stuck_events``, ``collisions``,
  ``oscillation``, ``mean_abs_dw``, ``sim_time``). Default:
  ``[-success_rate, time_to_goal_mean, -min_clearance_mean]``.

Outputs (in the output folder): ``runs.csv`` (one row per finished run, appended as runs
finish; re-running the same sweep skips the runs already there, keyed by a hash of the
scenario, the full parameters and the seed), ``summary.md`` (the ranked table), ``plot.png``
(success rate and mean minimum clearance against each swept parameter, averaged over the
others) and ``best.yaml`` (defaults + ``base_params`` + the best combination, ROS 1 layout).

With a Dask scheduler the workers need this package installed (same version); the scenarios
are loaded here and sent to the workers, so they need no shared file system.

Example::

    sweep = load_sweep("maps/sweeps/seed_example.yaml")
    result = execute(sweep, out_dir="/tmp/seed_sweep", workers=2)
    print(format_summary_md(result.summary, params=sweep.swept, limit=5))
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import hashlib
import itertools
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Container, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TextIO

import yaml

from planner.config.params import (
    Params,
    checked_value,
    did_you_mean,
    get_value,
    iter_params,
    overrides_from_nested,
    param_info,
    to_nested,
    to_yaml,
    with_values,
)
from planner.errors import HybridPlannerError, ParameterError, ScenarioError
from planner.fileio import write_bytes_atomic, write_text_atomic
from planner.sim.metrics import NUMERIC_METRICS

if TYPE_CHECKING:
    from planner.sim.scenario import Scenario


class SweepError(HybridPlannerError, ValueError):
    """A sweep file, its combinations or its output folder are invalid."""


SWEEP_KEYS = (
    "name",
    "description",
    "scenarios",
    "repeats",
    "grid",
    "sample",
    "rank_by",
    "base_params",
)
SAMPLE_KEYS = ("n", "seed", "ranges")
#: Numeric per-run metrics (fields of RunMetrics besides status and success).
RUN_METRICS = NUMERIC_METRICS
_INT_METRICS = frozenset({"replans", "stuck_events", "collisions"})
_OPTIONAL_METRICS = frozenset({"time_to_goal", "path_length", "path_ratio"})
RANK_METRICS = (
    "success_rate",
    "runs",
    "min_clearance_min",
    *(f"{m}_{s}" for m in RUN_METRICS for s in ("mean", "std")),
)
DEFAULT_RANK_BY = ("-success_rate", "time_to_goal_mean", "-min_clearance_mean")
RUN_COLUMNS_HEAD = ("key", "combo", "scenario", "seed")
RUN_COLUMNS_TAIL = ("status", "success", *RUN_METRICS, "message", "wall_time")

Value = bool | int | float | str
Assignment = tuple[tuple[str, Value], ...]
Row = dict[str, Any]


# ============================================================================ names and values


def resolve_param_name(key: str, paths: Sequence[str] | None = None) -> str:
    """``section.name`` as is, or a bare ``name`` that is unique among the parameters.

    Raises :class:`SweepError` listing the candidates of an ambiguous name, or suggesting
    close names for an unknown one.
    """
    all_paths = list(paths) if paths is not None else [i.path for i in iter_params()]
    key = str(key).strip()
    if key in all_paths:
        return key
    if "." not in key:
        hits = [p for p in all_paths if p.rsplit(".", 1)[-1] == key]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise SweepError(f"parameter name {key!r} is ambiguous: use one of {', '.join(hits)}")
    raise SweepError(f"unknown parameter {key!r}{did_you_mean(key, all_paths)}")


def _checked_value(path: str, value: Any) -> Value:
    out: Value = checked_value(param_info(path), value)
    return out


def _short_names(paths: Sequence[str]) -> dict[str, str]:
    """Bare names for display where they are unique among ``paths``."""
    tails = [p.rsplit(".", 1)[-1] for p in paths]
    return {p: (t if tails.count(t) == 1 else p) for p, t in zip(paths, tails, strict=True)}


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        text = f"{v:.6g}"
        return text if any(c in text for c in ".einf") else text + ".0"
    return str(v)


def describe(assignment: Assignment) -> str:
    """``att_gain=1.5, rep_gain=8`` for messages and tables."""
    names = _short_names([p for p, _ in assignment])
    return ", ".join(f"{names[p]}={_fmt_value(v)}" for p, v in assignment)


# ============================================================================ the sweep


@dataclass(frozen=True)
class RunSpec:
    """One run: a combination on a scenario with a seed. Picklable (plain data only).

    ``key`` is a stable hash of the scenario's content, the run's full parameters and the
    seed; ``overrides`` (base parameters + the combination) apply over the scenario's own.
    """

    key: str
    index: int
    combo: int
    scenario: str
    scenario_path: str
    seed: int
    values: Assignment
    overrides: Assignment


@dataclass(frozen=True, eq=False)
class Sweep:
    """A loaded sweep. ``combos`` assign a value to each of ``swept`` (in that order)."""

    name: str
    scenarios: tuple[Path, ...]
    swept: tuple[str, ...]
    combos: tuple[Assignment, ...]
    repeats: int = 1
    rank_by: tuple[str, ...] = DEFAULT_RANK_BY
    base: Assignment = ()
    description: str = ""
    source: str = "<sweep>"
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def total_runs(self) -> int:
        return len(self.combos) * len(self.scenarios) * self.repeats

    def scenario(self, i: int) -> Scenario:
        """The ``i``-th scenario, loaded once."""
        from planner.sim.scenario import load_scenario

        key = f"scenario:{i}"
        if key not in self._cache:
            path = self.scenarios[i]
            try:
                self._cache[key] = load_scenario(path)
            except ScenarioError as exc:
                raise SweepError(f"{self.source}: key 'scenarios': {exc}") from None
        sc: Scenario = self._cache[key]
        return sc

    def combo_params(self, combo: int) -> Params:
        """Defaults + base parameters + combination ``combo`` (what best.yaml exports)."""
        assignment = dict(self.base) | dict(self.combos[combo])
        try:
            return with_values(Params(), assignment)
        except ParameterError as exc:
            raise SweepError(
                f"{self.source}: combination {combo} ({describe(self.combos[combo])}): {exc}"
            ) from None

    def runs(self) -> list[RunSpec]:
        """Every run, combination-major (then scenario, then repeat); validates everything."""
        cached = self._cache.get("runs")
        if cached is not None:
            return list(cached)
        from planner.sim.simulator import with_seed

        digests = [_scenario_digest(self.scenario(j)) for j in range(len(self.scenarios))]
        specs: list[RunSpec] = []
        for c, assignment in enumerate(self.combos):
            self.combo_params(c)
            overrides = tuple((dict(self.base) | dict(assignment)).items())
            for j in range(len(self.scenarios)):
                sc = self.scenario(j)
                try:
                    params = with_values(sc.params, dict(overrides))
                except ParameterError as exc:
                    raise SweepError(
                        f"{self.source}: combination {c} ({describe(assignment)}) on scenario "
                        f"{sc.name}: {exc}"
                    ) from None
                for r in range(self.repeats):
                    seed = params.simulation.seed + r
                    full = to_nested(with_seed(params, seed))
                    key = _run_key(digests[j], full)
                    specs.append(
                        RunSpec(
                            key=key,
                            index=len(specs),
                            combo=c,
                            scenario=sc.name,
                            scenario_path=str(self.scenarios[j]),
                            seed=seed,
                            values=assignment,
                            overrides=overrides,
                        )
                    )
        keys = {s.key for s in specs}
        if len(keys) != len(specs):
            raise SweepError(f"{self.source}: two runs are identical (a scenario listed twice?)")
        self._cache["runs"] = tuple(specs)
        return specs

    def check(self) -> Sweep:
        """Validate every combination on every scenario (raises SweepError); returns self."""
        self.runs()
        return self


def _scenario_digest(sc: Scenario) -> str:
    """What the scenario contributes besides its parameters: name, start, goal, moving
    obstacles and the map's cells (not its file text, so comments can change)."""
    h = hashlib.sha256()
    h.update(repr((sc.name, sc.start, sc.goal, sc.obstacles)).encode())
    g = sc.map.grid
    h.update(repr((g.data.shape, g.resolution, tuple(g.origin))).encode())
    h.update(g.data.tobytes())
    return h.hexdigest()


def _run_key(scenario_digest: str, params_nested: Mapping[str, Any]) -> str:
    text = json.dumps(
        {"v": 1, "scenario": scenario_digest, "params": params_nested},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ============================================================================ loading


def _err(source: str, key: str, problem: str) -> SweepError:
    return SweepError(f"{source}: key '{key}': {problem}")


def _swept_param(source: str, key: str, raw_key: object, seen: Container[str]) -> str:
    """The parameter path a sweep key names; not the seed, not one already in ``seen``."""
    try:
        path = resolve_param_name(str(raw_key))
    except SweepError as exc:
        raise _err(source, key, str(exc)) from None
    if path in seen:
        raise _err(source, key, f"{path} is listed twice")
    if path == "simulation.seed":
        raise _err(source, key, "the seed cannot be swept: use 'repeats'")
    return path


def _str_list(value: Any, source: str, key: str) -> list[str]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        raise _err(source, key, f"expected a non-empty list, got {value!r}")
    for v in items:
        if not isinstance(v, str) or not v.strip():
            raise _err(source, key, f"expected strings, got {v!r}")
    return [v.strip() for v in items]


def _parse_rank_by(value: Any, source: str) -> tuple[str, ...]:
    out = []
    for item in _str_list(value, source, "rank_by"):
        name = item.lstrip("+-").strip()
        if name not in RANK_METRICS:
            hint = did_you_mean(name, RANK_METRICS)
            raise _err(source, "rank_by", f"unknown metric {name!r}{hint}")
        out.append(("-" if item.startswith("-") else "") + name)
    return tuple(out)


def _parse_grid(value: Any, source: str) -> tuple[tuple[str, ...], tuple[Assignment, ...]]:
    if not isinstance(value, Mapping) or not value:
        raise _err(source, "grid", "expected a mapping of parameter: [values]")
    paths: list[str] = []
    lists: list[list[Value]] = []
    for raw_key, raw_values in value.items():
        key = f"grid.{raw_key}"
        path = _swept_param(source, key, raw_key, paths)
        items = raw_values if isinstance(raw_values, list) else [raw_values]
        if not items:
            raise _err(source, key, "expected at least one value")
        vals: list[Value] = []
        for v in items:
            try:
                cv = _checked_value(path, v)
            except ParameterError as exc:
                raise _err(source, key, str(exc)) from None
            if cv in vals:
                raise _err(source, key, f"value {v!r} is listed twice")
            vals.append(cv)
        paths.append(path)
        lists.append(vals)
    combos = tuple(tuple(zip(paths, combo, strict=True)) for combo in itertools.product(*lists))
    return tuple(paths), combos


def sample_combos(
    ranges: Mapping[str, tuple[float, float]], n: int, seed: int
) -> tuple[Assignment, ...]:
    """``n`` uniform draws in the ``[low, high]`` ranges (by path), reproducible by seed."""
    import numpy as np

    paths = list(ranges)
    rng = np.random.default_rng(seed)
    u = rng.random((n, len(paths)))
    combos: list[Assignment] = []
    for row in u:
        combo: list[tuple[str, Value]] = []
        for path, x in zip(paths, row, strict=True):
            lo, hi = ranges[path]
            v = lo + float(x) * (hi - lo)
            if param_info(path).spec.kind is int:
                val: Value = int(min(max(round(v), math.ceil(lo)), math.floor(hi)))
            else:
                val = min(max(float(f"{v:.6g}"), lo), hi)
            combo.append((path, val))
        combos.append(tuple(combo))
    return tuple(combos)


def _parse_sample(value: Any, source: str) -> tuple[tuple[str, ...], tuple[Assignment, ...]]:
    if not isinstance(value, Mapping):
        raise _err(source, "sample", "expected a mapping with n, seed and ranges")
    for k in value:
        if k not in SAMPLE_KEYS:
            hint = did_you_mean(str(k), SAMPLE_KEYS, n=1)
            raise _err(source, f"sample.{k}", f"unknown key{hint}; known keys: n, seed, ranges")
    n = value.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _err(source, "sample.n", f"expected a positive integer, got {n!r}")
    seed = value.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err(source, "sample.seed", f"expected a non-negative integer, got {seed!r}")
    raw = value.get("ranges")
    if not isinstance(raw, Mapping) or not raw:
        raise _err(source, "sample.ranges", "expected a mapping of parameter: [low, high]")
    ranges: dict[str, tuple[float, float]] = {}
    for raw_key, rng in raw.items():
        key = f"sample.ranges.{raw_key}"
        path = _swept_param(source, key, raw_key, ranges)
        info = param_info(path)
        if info.spec.kind not in (int, float) or info.spec.choices is not None:
            raise _err(source, key, f"{path} is not numeric: put it in a grid instead")
        if not isinstance(rng, list) or len(rng) != 2:
            raise _err(source, key, f"expected [low, high], got {rng!r}")
        try:
            lo, hi = (float(_checked_value(path, v)) for v in rng)
        except ParameterError as exc:
            raise _err(source, key, str(exc)) from None
        if lo > hi:
            raise _err(source, key, f"low {lo:g} is above high {hi:g}")
        ranges[path] = (lo, hi)
    return tuple(ranges), sample_combos(ranges, n, seed)


def parse_sweep(data: Any, *, source: str, base_dir: Path) -> Sweep:
    """Build and validate a :class:`Sweep` from a parsed mapping (see the module doc)."""
    if not isinstance(data, Mapping):
        raise SweepError(f"{source}: a sweep must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in SWEEP_KEYS:
            hint = did_you_mean(str(key), SWEEP_KEYS, n=1)
            raise _err(source, str(key), f"unknown key{hint}; known keys: {', '.join(SWEEP_KEYS)}")
    if "scenarios" not in data:
        raise _err(source, "scenarios", "missing")
    scen = tuple(
        (base_dir / p).resolve() for p in _str_list(data["scenarios"], source, "scenarios")
    )
    if len(set(scen)) != len(scen):
        raise _err(source, "scenarios", "a scenario is listed twice")
    repeats = data.get("repeats", 1)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise _err(source, "repeats", f"expected a positive integer, got {repeats!r}")
    if ("grid" in data) == ("sample" in data):
        raise _err(source, "grid", "give exactly one of 'grid' or 'sample'")
    if "grid" in data:
        swept, combos = _parse_grid(data["grid"], source)
    else:
        swept, combos = _parse_sample(data["sample"], source)
    rank_by = _parse_rank_by(data["rank_by"], source) if "rank_by" in data else DEFAULT_RANK_BY
    try:
        over = overrides_from_nested(data.get("base_params"), source="base_params")
        base = tuple((p, _checked_value(p, v)) for p, v in over.items())
    except ParameterError as exc:
        raise _err(source, "base_params", str(exc)) from None
    name = data.get("name") or Path(source).stem
    if not isinstance(name, str):
        raise _err(source, "name", f"expected a string, got {name!r}")
    sweep = Sweep(
        name=name.strip(),
        scenarios=scen,
        swept=swept,
        combos=combos,
        repeats=repeats,
        rank_by=rank_by,
        base=base,
        description=str(data.get("description") or ""),
        source=source,
    )
    return sweep.check()


def load_sweep(path: str | os.PathLike[str]) -> Sweep:
    """Load and validate a sweep YAML; problems raise SweepError (or ParameterError)."""
    p = Path(path)
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"{source}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"{source}: cannot read the file ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise SweepError(f"{source}: not valid YAML{where}") from None
    return parse_sweep(data, source=source, base_dir=p.resolve().parent)


def _values_around(params: Params, path: str, rel_step: float) -> list[Value]:
    info = param_info(path)
    spec = info.spec
    cur = get_value(params, path)
    if spec.kind is bool:
        return [cur, not cur]
    if spec.choices is not None:
        return [cur, *(c for c in spec.choices if c != cur)]
    delta = abs(float(cur)) * rel_step or (spec.step or rel_step)
    out: list[Value] = []
    for v in (float(cur) - delta, float(cur), float(cur) + delta):
        if spec.min is not None:
            v = max(v, spec.min)
        if spec.max is not None:
            v = min(v, spec.max)
        val: Value = int(round(v)) if spec.kind is int else float(f"{v:.6g}")
        if val not in out:
            out.append(val)
    return out


def small_sweep_around(
    params: Params,
    scenario_path: str | os.PathLike[str],
    *,
    names: Sequence[str],
    rel_step: float = 0.2,
    repeats: int = 2,
) -> Sweep:
    """A quick sweep for the studio: each named parameter at (current - step, current,
    current + step), step = ``rel_step`` x the current value (or the slider step at 0),
    clipped to the bounds; booleans both ways, choices all of them. Every run uses
    ``params`` (seeds ``params.simulation.seed + 0..repeats-1``); values or combinations
    that the cross-field rules reject are left out."""
    if not names:
        raise SweepError("small_sweep_around needs at least one parameter name")
    if rel_step <= 0 or not math.isfinite(rel_step):
        raise SweepError(f"rel_step must be positive, got {rel_step!r}")
    paths: list[str] = []
    for n in names:
        p = resolve_param_name(n)
        if p == "simulation.seed":
            raise SweepError("the seed cannot be swept: use repeats")
        if p not in paths:
            paths.append(p)
    lists: list[list[Value]] = []
    for p in paths:
        vals = []
        for v in _values_around(params, p, rel_step):
            try:
                with_values(params, {p: v})
            except ParameterError:
                continue
            vals.append(v)
        lists.append(sorted(vals, key=_sort_key))
    combos: list[Assignment] = []
    for combo in itertools.product(*lists):
        a = tuple(zip(paths, combo, strict=True))
        try:
            with_values(params, dict(a))
        except ParameterError:
            continue
        combos.append(a)
    base = tuple((i.path, get_value(params, i.path)) for i in iter_params())
    sc_path = Path(scenario_path).resolve()
    return Sweep(
        name=f"around_{sc_path.stem}",
        scenarios=(sc_path,),
        swept=tuple(paths),
        combos=tuple(combos),
        repeats=repeats,
        base=base,
        description=f"{', '.join(paths)} around their current values (+-{rel_step:g})",
        source=f"<sweep around {sc_path.name}>",
    ).check()


# ============================================================================ one run

_SCENARIOS: dict[str, Scenario] = {}


def run_columns(sweep: Sweep) -> list[str]:
    """The columns of runs.csv."""
    return [*RUN_COLUMNS_HEAD, *sweep.swept, *RUN_COLUMNS_TAIL]


def run_one(spec: RunSpec, scenario: Scenario | None = None) -> Row:
    """Run one spec and return its flat row (a pure function of the spec; only
    ``wall_time`` varies). The scenario is loaded from ``spec.scenario_path`` once per
    process unless given."""
    from planner.sim.metrics import RunMetrics

    t0 = time.perf_counter()
    if scenario is None:
        scenario = _SCENARIOS.get(spec.scenario_path)
        if scenario is None:
            from planner.sim.scenario import load_scenario

            scenario = _SCENARIOS[spec.scenario_path] = load_scenario(spec.scenario_path)
    message = ""
    try:
        params = with_values(scenario.params, dict(spec.overrides))
        sim = scenario.make_simulator(params=params, seed=spec.seed)
        m = sim.run()
        message = sim.message if m.status != "reached" else ""
    except (HybridPlannerError, ValueError, ArithmeticError) as exc:
        # A bad combination, not a broken installation: record it and go on with the sweep.
        m = RunMetrics(
            status="error",
            success=False,
            time_to_goal=None,
            sim_time=0.0,
            distance=0.0,
            path_length=None,
            path_ratio=None,
            min_clearance=math.inf,
            replans=0,
            stuck_events=0,
            collisions=0,
            oscillation=0.0,
            mean_abs_dw=0.0,
        )
        message = f"{type(exc).__name__}: {exc}"
    row: Row = {
        "key": spec.key,
        "combo": spec.combo,
        "scenario": spec.scenario,
        "seed": spec.seed,
    }
    row.update(dict(spec.values))
    metrics = m.to_dict()
    row.update({k: metrics[k] for k in ("status", "success", *RUN_METRICS)})
    row["message"] = " ".join(str(message).split())
    row["wall_time"] = time.perf_counter() - t0
    return row


# ============================================================================ runs.csv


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


# ============================================================================ progress


def _fmt_duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{sec:02d}s" if m else f"{sec}s")


class ProgressReporter:
    """Runs done, rate and ETA on ``stream``: one line updated in place on a TTY (at most
    ~10 times a second), otherwise a new line at every ~10 % and at the end."""

    def __init__(
        self,
        total: int,
        *,
        stream: TextIO | None,
        done: int = 0,
        label: str = "sweep",
        tty: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.stream = stream
        self.label = label
        isatty = getattr(stream, "isatty", None)
        self.tty = bool(tty if tty is not None else (callable(isatty) and isatty()))
        self.clock = clock
        self.t0 = clock()
        self._last_draw = -math.inf
        self._last_decile = self._decile()
        self._width = 0

    def _decile(self) -> int:
        return (10 * self.done) // self.total if self.total else 10

    def message(self, text: str) -> None:
        if self.stream is not None:
            self._clear()
            self.stream.write(text + "\n")
            self.stream.flush()

    def line(self) -> str:
        new = self.done - self.start_done
        elapsed = self.clock() - self.t0
        rate = new / elapsed if elapsed > 0 and new > 0 else 0.0
        left = self.total - self.done
        eta = left / rate if rate > 0 else (0.0 if left == 0 else math.inf)
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(20 * frac))
        return (
            f"{self.label} [{bar:<20}] {self.done}/{self.total} runs {100 * frac:3.0f}%  "
            f"{rate:.2f} runs/s  elapsed {_fmt_duration(elapsed)}  ETA {_fmt_duration(eta)}"
        )

    def _clear(self) -> None:
        if self.tty and self._width and self.stream is not None:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.stream is None:
            return
        now = self.clock()
        final = self.done >= self.total
        if self.tty:
            if final or now - self._last_draw >= 0.1:
                text = self.line()
                pad = max(0, self._width - len(text))
                self.stream.write("\r" + text + " " * pad)
                self.stream.flush()
                self._width = len(text)
                self._last_draw = now
        else:
            d = self._decile()
            if d > self._last_decile or final:
                self._last_decile = d
                self.stream.write(self.line() + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.stream is not None and self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


# ============================================================================ executors


class _LocalBackend:
    """Local processes (spawn/forkserver); workers ignore SIGINT so Ctrl-C reaches only us."""

    def __init__(self, workers: int) -> None:
        import multiprocessing as mp

        method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        self.where = f"{workers} local process{'es' if workers != 1 else ''}"
        self.pool = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=mp.get_context(method), initializer=_worker_init
        )

    def submit(self, specs: Sequence[RunSpec], scenarios: Mapping[str, Any]) -> dict[Any, RunSpec]:
        return {self.pool.submit(run_one, s): s for s in specs}

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        return cf.as_completed(list(futures))

    def stop(self, futures: Iterable[Any]) -> list[Any]:
        """Cancel pending work; wait for running runs; return the futures that finished."""
        futs = list(futures)
        for f in futs:
            f.cancel()
        try:
            self.pool.shutdown(wait=True, cancel_futures=True)
        except KeyboardInterrupt:
            pass
        return [f for f in futs if f.done() and not f.cancelled() and f.exception() is None]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _DaskBackend:
    """An existing Dask distributed cluster (``distributed.Client(address)``)."""

    def __init__(self, address: str) -> None:
        try:
            import distributed
        except ImportError:
            raise SweepError("--scheduler needs Dask: pip install 'dask[distributed]'") from None
        self._as_completed = distributed.as_completed
        try:
            self.client = distributed.Client(address, set_as_default=False, timeout="15s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
        self.where = f"Dask scheduler {address}"

    def submit(self, specs: Sequence[RunSpec], scenarios: Mapping[str, Any]) -> dict[Any, RunSpec]:
        shared = {
            path: self.client.scatter(sc, broadcast=True, hash=False)
            for path, sc in scenarios.items()
        }
        return {
            self.client.submit(run_one, s, shared[s.scenario_path], pure=False): s for s in specs
        }

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        return iter(self._as_completed(list(futures), loop=self.client.loop))

    def stop(self, futures: Iterable[Any]) -> list[Any]:
        futs = list(futures)
        pending = [f for f in futs if not f.done()]
        if pending:
            self.client.cancel(pending)
        return [f for f in futs if f.status == "finished"]

    def close(self) -> None:
        self.client.close()


# ============================================================================ execute


@dataclass(frozen=True)
class SweepResult:
    """What :func:`execute` did. ``rows`` are the sweep's finished runs in run order."""

    sweep: Sweep
    out_dir: Path
    rows: list[Row]
    summary: list[dict[str, Any]]
    total: int
    resumed: int
    executed: int
    dropped: int
    interrupted: bool
    wall_time: float
    files: dict[str, Path]

    @property
    def best(self) -> dict[str, Any] | None:
        return self.summary[0] if self.summary else None

    @property
    def runs_per_second(self) -> float:
        return self.executed / self.wall_time if self.wall_time > 0 else 0.0


def execute(
    sweep: Sweep,
    *,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: str | None = None,
    progress: TextIO | Literal["stderr"] | None = "stderr",
    on_row: Callable[[Row], None] | None = None,
) -> SweepResult:
    """Run the sweep's unfinished runs and write the outputs (see the module doc).

    Local processes by default (``workers``, default all cores), or the Dask cluster at
    ``scheduler`` (``tcp://host:port``). ``progress`` is a text stream (default: the
    current ``sys.stderr``) or None for silence. Rows are appended to runs.csv as runs finish;
    runs already there are skipped. On KeyboardInterrupt (or one raised by ``on_row``, which
    is called after each new row) pending runs are cancelled, the finished ones kept, the
    outputs written from them, and the result returned with ``interrupted=True``.
    """
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    if workers is not None and scheduler:
        raise SweepError("--workers does not apply with --scheduler (the cluster has its own)")
    t_start = time.perf_counter()
    specs = sweep.runs()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = RunLog(out / "runs.csv", run_columns(sweep))
    by_key = {s.key: s for s in specs}
    done: dict[str, Row] = {k: r for k, r in log.rows.items() if k in by_key}
    todo = [s for s in specs if s.key not in done]
    resumed = len(done)
    stream = sys.stderr if progress == "stderr" else progress
    reporter = ProgressReporter(len(specs), stream=stream, done=resumed, label=sweep.name)
    executed = 0
    interrupted = False
    try:
        if todo:
            backend: _LocalBackend | _DaskBackend
            if scheduler:
                backend = _DaskBackend(scheduler)
            else:
                n = min(workers or os.cpu_count() or 1, len(todo))
                backend = _LocalBackend(n)
            reporter.message(
                f"sweep {sweep.name}: {len(specs)} runs ({len(sweep.combos)} combinations x "
                f"{len(sweep.scenarios)} scenarios x {sweep.repeats} repeats); "
                f"{resumed} already in runs.csv, {len(todo)} to run on {backend.where}"
                + (f"; dropped {log.dropped} partial line(s)" if log.dropped else "")
            )
            reporter.t0 = reporter.clock()
            futures: dict[Any, RunSpec] = {}
            consumed: set[Any] = set()
            try:
                used = {s.scenario_path for s in todo}
                scenarios = {
                    str(p): sweep.scenario(j)
                    for j, p in enumerate(sweep.scenarios)
                    if str(p) in used
                }
                futures = backend.submit(todo, scenarios)
                for fut in backend.as_completed(futures):
                    consumed.add(fut)
                    row = fut.result()
                    log.append(row)
                    done[row["key"]] = row
                    executed += 1
                    reporter.update()
                    if on_row is not None:
                        on_row(row)
            except KeyboardInterrupt:
                interrupted = True
                for fut in backend.stop(f for f in futures if f not in consumed):
                    row = fut.result()
                    log.append(row)
                    done[row["key"]] = row
                    executed += 1
                    reporter.update()
            except cf.process.BrokenProcessPool:
                raise SweepError(
                    "a worker process died; the finished runs are kept in runs.csv (run the "
                    "sweep again to resume). A script that runs sweeps must guard its code "
                    "with `if __name__ == '__main__':` (workers are spawned, not forked)"
                ) from None
            finally:
                backend.close()
        else:
            reporter.message(
                f"sweep {sweep.name}: all {len(specs)} runs already in {log.path}; "
                "writing the summary"
            )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        log.close()
        reporter.close()
    rows = [dict(done[s.key], combo=s.combo) for s in specs if s.key in done]
    summary = summarize(rows, sweep.rank_by, params=sweep.swept)
    notes = [
        f"{len(rows)} of {len(specs)} runs: {len(sweep.combos)} combinations x "
        f"{len(sweep.scenarios)} scenarios x {sweep.repeats} repeats; ranked by "
        f"{', '.join(sweep.rank_by)}.",
        "Scenarios: " + ", ".join(sweep.scenario(j).name for j in range(len(sweep.scenarios))),
    ]
    if interrupted:
        notes.append(f"Interrupted: {len(specs) - len(rows)} runs not done (re-run to resume).")
    files = {
        "runs.csv": log.path.resolve(),
        **write_outputs(sweep, rows, summary, out, notes=notes),
    }
    return SweepResult(
        sweep=sweep,
        out_dir=out,
        rows=rows,
        summary=summary,
        total=len(specs),
        resumed=resumed,
        executed=executed,
        dropped=log.dropped,
        interrupted=interrupted,
        wall_time=time.perf_counter() - t_start,
        files=files,
    )


# ============================================================================ summary


def _row_metrics(row: Row) -> Any:
    from planner.sim.metrics import RunMetrics

    kw: dict[str, Any] = {m: row.get(m) for m in RUN_METRICS}
    return RunMetrics(status=str(row["status"]), success=bool(row["success"]), **kw)


def _is_param(path: str) -> bool:
    try:
        param_info(path)
    except ParameterError:
        return False
    return True


def _sort_key(v: Any) -> tuple[int, Any]:
    if isinstance(v, bool):
        return (0, int(v))
    if isinstance(v, int | float):
        return (1, float(v))
    return (2, str(v))


def summarize(
    rows: Sequence[Row], rank_by: Sequence[str] = DEFAULT_RANK_BY, *, params: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """One ranked entry per combination: ``rank``, ``combo``, ``params`` (the values of
    ``params`` columns), ``failures`` ({scenario: count}) and the aggregate metrics of
    :func:`planner.sim.metrics.aggregate` plus ``min_clearance_min``."""
    from planner.sim.metrics import aggregate

    groups: dict[int, list[Row]] = {}
    for r in rows:
        groups.setdefault(int(r["combo"]), []).append(r)
    out: list[dict[str, Any]] = []
    for combo, rs in groups.items():
        agg = aggregate([_row_metrics(r) for r in rs])
        clear = [float(r["min_clearance"]) for r in rs if math.isfinite(float(r["min_clearance"]))]
        failures: dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                failures[str(r["scenario"])] = failures.get(str(r["scenario"]), 0) + 1
        entry: dict[str, Any] = {
            "combo": combo,
            "params": {p: rs[0].get(p) for p in params},
            **agg,
            "min_clearance_min": min(clear) if clear else None,
            "failures": failures,
        }
        out.append(entry)
    out.sort(key=lambda e: _rank_key(e, rank_by))
    for i, e in enumerate(out):
        e["rank"] = i + 1
    return out


def _rank_key(entry: Mapping[str, Any], rank_by: Sequence[str]) -> tuple[Any, ...]:
    parts: list[Any] = []
    for item in rank_by:
        desc = item.startswith("-")
        v = entry.get(item.lstrip("+-"))
        if v is None or not math.isfinite(float(v)):
            parts.append((1, 0.0))
        else:
            parts.append((0, -float(v) if desc else float(v)))
    parts.append(entry["combo"])
    return tuple(parts)


def _cell(v: Any, fmt: str = ".2f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(float(v), fmt)


def format_summary_md(
    summary: Sequence[Mapping[str, Any]],
    *,
    params: Sequence[str],
    title: str = "",
    notes: Sequence[str] = (),
    limit: int | None = None,
) -> str:
    """The ranked summary as a Markdown table (``limit`` rows at most)."""
    names = _short_names(list(params))
    head = [
        "rank",
        "combo",
        *(names[p] for p in params),
        "runs",
        "success",
        "time (s)",
        "path (m)",
        "driven (m)",
        "min clearance (m)",
        "worst clearance (m)",
        "replans",
        "failures",
    ]
    lines: list[str] = []
    if title:
        lines += [f"# {title}", ""]
    for n in notes:
        lines += [n, ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---:" if h != "failures" else "---" for h in head) + "|")
    shown = summary if limit is None else summary[:limit]
    for e in shown:
        fails = ", ".join(f"{k} x{v}" for k, v in sorted(e["failures"].items()))
        cells = [
            str(e["rank"]),
            str(e["combo"]),
            *(_fmt_value(e["params"].get(p)) for p in params),
            str(e["runs"]),
            f"{100 * float(e['success_rate']):.0f}%",
            _cell(e.get("time_to_goal_mean")),
            _cell(e.get("path_length_mean")),
            _cell(e.get("distance_mean")),
            _cell(e.get("min_clearance_mean"), ".3f"),
            _cell(e.get("min_clearance_min"), ".3f"),
            _cell(e.get("replans_mean"), ".1f"),
            fails,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if limit is not None and len(summary) > limit:
        lines += ["", f"({len(summary) - limit} more combinations not shown)"]
    lines += [
        "",
        "time: mean time to goal over the runs that reached it; path: planned (initial A*) "
        "length; driven: distance driven; min clearance: mean over runs of each run's minimum "
        "distance to an obstacle (worst: the smallest); replans: mean per run.",
    ]
    return "\n".join(lines) + "\n"


def marginal(rows: Sequence[Row], path: str, *, max_points: int = 8) -> list[dict[str, Any]]:
    """Success rate and mean minimum clearance at each value of ``path``, averaged over
    every other parameter (numeric values with more than ``max_points`` distinct values,
    as in sample mode, are binned into ``max_points`` equal-width bins)."""
    choices = param_info(path).spec.choices if _is_param(path) else None

    def order(v: Any) -> tuple[Any, ...]:  # string choices in their declared order
        if choices and isinstance(v, str) and v in choices:
            return (0, choices.index(v))
        return (1, *_sort_key(v))

    values = sorted({r[path] for r in rows}, key=order)
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    groups: dict[Any, list[Row]] = {}
    if numeric and len(values) > max_points:
        lo, hi = float(values[0]), float(values[-1])
        width = (hi - lo) / max_points
        for r in rows:
            b = min(int((float(r[path]) - lo) / width), max_points - 1)
            groups.setdefault(b, []).append(r)
    else:
        for r in rows:
            groups.setdefault(r[path], []).append(r)
    out = []
    for k in sorted(groups, key=_sort_key if numeric else order):
        rs = groups[k]
        clear = [float(r["min_clearance"]) for r in rs if math.isfinite(float(r["min_clearance"]))]
        x = sum(float(r[path]) for r in rs) / len(rs) if numeric else k
        out.append(
            {
                "x": x,
                "runs": len(rs),
                "success_rate": sum(bool(r["success"]) for r in rs) / len(rs),
                "min_clearance_mean": sum(clear) / len(clear) if clear else None,
            }
        )
    return out


def _clearance_range(values: Sequence[float | None]) -> tuple[float, float] | None:
    """An axis range around the values, at least 5 cm (or 20 % of the largest) tall, so
    that millimetre differences do not look like trends."""
    from planner.tuning.plotting import nice_ticks

    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None
    lo, hi = min(vals), max(vals)
    mid = 0.5 * (lo + hi)
    half = max(0.6 * (hi - lo), 0.025, 0.1 * abs(hi))
    a, b = mid - half, mid + half
    if lo >= 0.0:
        a = max(a, 0.0)
    ticks = nice_ticks(a, b, 4)
    return (ticks[0], ticks[-1])


def plot_png(rows: Sequence[Row], swept: Sequence[str], *, title: str) -> bytes:
    """plot.png: one panel per swept parameter that takes two or more values."""
    from planner.tuning.plotting import BLUE, ORANGE, Panel, Series, panels_png

    def pct(v: float) -> str:
        return f"{100 * v:.0f}%"

    panels = []
    for p in swept:
        pts = marginal(rows, p)
        if len(pts) < 2:
            continue
        info = param_info(p)
        numeric = info.spec.kind in (int, float) and info.spec.choices is None
        unit = f" ({info.spec.unit})" if info.spec.unit else ""
        succ = Series("success rate", [q["success_rate"] for q in pts], BLUE, "circle", pct)
        clear = Series(
            "mean min clearance (m)", [q["min_clearance_mean"] for q in pts], ORANGE, "square"
        )
        panels.append(
            Panel(
                title=info.name + unit,
                x=[float(q["x"]) if numeric else float(i) for i, q in enumerate(pts)],
                x_labels=None if numeric else [str(q["x"]) for q in pts],
                x_title=p,
                left=succ,
                right=clear,
                left_range=(0.0, 1.05),
                right_range=_clearance_range(clear.values),
            )
        )
    legend = [
        Series("success rate", [], BLUE, "circle"),
        Series("mean min clearance (m)", [], ORANGE, "square"),
    ]
    return panels_png(
        panels,
        title=title,
        subtitle=f"{len(rows)} runs; each point averages over the other parameters",
        legend=legend,
    )


def write_outputs(
    sweep: Sweep,
    rows: Sequence[Row],
    summary: Sequence[Mapping[str, Any]],
    out_dir: str | os.PathLike[str],
    *,
    notes: Sequence[str] = (),
) -> dict[str, Path]:
    """Write summary.md, plot.png and best.yaml (atomically); returns their paths. plot.png
    and best.yaml need at least one finished run."""
    out = Path(out_dir)
    files: dict[str, Path] = {}
    md = format_summary_md(summary, params=sweep.swept, title=f"Sweep {sweep.name}", notes=notes)
    files["summary.md"] = write_text_atomic(out / "summary.md", md)
    if not rows:
        return files
    files["plot.png"] = write_bytes_atomic(
        out / "plot.png", plot_png(rows, sweep.swept, title=f"Sweep {sweep.name}")
    )
    best = summary[0]
    header = (
        f"Best parameters of sweep {sweep.name} (combination {best['combo']}: "
        f"{describe(sweep.combos[best['combo']])})\n"
        f"success rate {100 * float(best['success_rate']):.0f}% over {best['runs']} runs; "
        f"ranked by {', '.join(sweep.rank_by)}"
    )
    text = to_yaml(sweep.combo_params(int(best["combo"])), layout="ros1", header=header)
    files["best.yaml"] = write_text_atomic(out / "best.yaml", text)
    return files


# ============================================================================ CLI


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``sweep SWEEP.yaml [--workers N] [--scheduler ADDRESS] [--out DIR]``."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep over scenarios (local processes or a Dask cluster)",
        description="Run every parameter combination of a sweep file on its scenarios, "
        "rank them and write runs.csv, summary.md, plot.png and best.yaml. Re-running "
        "resumes: runs already in runs.csv are skipped.",
    )
    p.add_argument("sweep", metavar="SWEEP.yaml", help="sweep file (see maps/sweeps/)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: all cores)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://HOST:8786 (needs dask[distributed])",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: ./sweep-NAME); resumes if it exists"
    )
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    """The ``sweep`` subcommand: 0 when done, 130 when interrupted (results kept)."""
    sweep = load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path(f"sweep-{sweep.name}")
    result = execute(sweep, out_dir=out, workers=args.workers, scheduler=args.scheduler)
    print(
        format_summary_md(
            result.summary, params=sweep.swept, title=f"Sweep {sweep.name}", limit=20
        ),
        end="",
    )
    rate = f", {result.runs_per_second:.2f} runs/s" if result.executed else ""
    print(
        f"\n{len(result.rows)}/{result.total} runs ({result.executed} new{rate}) in "
        f"{result.wall_time:.1f} s"
    )
    for path in result.files.values():
        print(f"wrote {path}")
    if result.interrupted:
        print("interrupted: re-run the same command to resume", file=sys.stderr)
        return 130
    return 0


__all__ = [
    "DEFAULT_RANK_BY",
    "RANK_METRICS",
    "ProgressReporter",
    "RunLog",
    "RunSpec",
    "Sweep",
    "SweepError",
    "SweepResult",
    "add_cli",
    "cmd_sweep",
    "describe",
    "execute",
    "format_summary_md",
    "load_sweep",
    "marginal",
    "parse_sweep",
    "plot_png",
    "resolve_param_name",
    "run_columns",
    "run_one",
    "sample_combos",
    "small_sweep_around",
    "summarize",
    "write_outputs",
]
