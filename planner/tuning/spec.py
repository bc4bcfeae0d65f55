"""The sweep spec: a sweep YAML parsed and validated into a :class:`Sweep` of run specs.

The file format (``scenarios``, ``grid`` or ``sample``, ``repeats``, ``rank_by``,
``base_params``) is described in :mod:`planner.tuning.sweep`. :func:`resolve_param_name`
turns a swept key (``section.name`` or a unique bare name) into a parameter path;
:func:`small_sweep_around` builds the studio's quick sweep around the current parameters.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import stat
from collections.abc import Container, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.config.params import (
    Params,
    checked_value,
    did_you_mean,
    get_value,
    iter_params,
    overrides_from_nested,
    param_info,
    resolve,
    to_nested,
    with_values,
)
from planner.errors import HybridPlannerError, ParameterError, ScenarioError
from planner.fileio import load_yaml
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
RANK_METRICS = (
    "success_rate",
    "runs",
    "min_clearance_min",
    *(f"{m}_{s}" for m in RUN_METRICS for s in ("mean", "std")),
)
DEFAULT_RANK_BY = ("-success_rate", "time_to_goal_mean", "-min_clearance_mean")
#: The largest seed (``simulation.seed``'s bound in the parameter tree).
SEED_MAX = 2**31 - 1

#: Runs a sweep may have without ``--yes`` (``max_runs`` of :func:`parse_sweep`): 28 times
#: the seed's example, about 1.6 hours on two cores.
MAX_RUNS = 20_000
#: Runs no sweep may have: every run spec is built (and hashed) in memory when the sweep
#: loads, about 0.5 ms and 1 kB each.
HARD_MAX_RUNS = 1_000_000
#: Sweep files larger than this are refused before reading.
MAX_SWEEP_BYTES = 16 * 1024 * 1024
#: What ``name`` may be: a plain file name (the default output folder is ``sweep-NAME``).
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")

Value = bool | int | float | str
Assignment = tuple[tuple[str, Value], ...]
Row = dict[str, Any]


# ============================================================================ names and values


def resolve_param_name(key: str) -> str:
    """The canonical ``node.key`` of a swept parameter, named in any form ``--set`` takes
    (canonical, an alias such as ``local_planner.att_gain``, a unique bare key): the one
    resolver of :mod:`planner.config.names`.

    Raises :class:`SweepError` with that resolver's message (candidates of an ambiguous
    name, close names for an unknown one), and for ``dt``, whose values would have to be
    converted: sweep ``apf_local.controller_frequency`` instead.
    """
    try:
        r = resolve(str(key))
    except ParameterError as exc:
        raise SweepError(str(exc)) from None
    if r.convert is not None:
        raise SweepError(f"{key!r} is the old control period (s): sweep {r.info.path} (Hz) instead")
    return r.info.path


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


def _sort_key(v: Any) -> tuple[int, Any]:
    if isinstance(v, bool):
        return (0, int(v))
    if isinstance(v, int | float):
        return (1, float(v))
    return (2, str(v))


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
    #: Seeds are the scenario's seed + ``seed_offset`` + 0 .. repeats-1 (the held-out runs of
    #: a tuning study use unseen seeds this way).
    seed_offset: int = 0
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def total_runs(self) -> int:
        return len(self.combos) * len(self.scenarios) * self.repeats

    def scenario(self, i: int) -> Scenario:
        """The ``i``-th scenario, loaded once."""
        from planner.sim.session import load_any

        key = f"scenario:{i}"
        if key not in self._cache:
            path = self.scenarios[i]
            try:
                self._cache[key] = load_any(path)
            except ScenarioError as exc:
                raise SweepError(f"{self.source}: key 'scenarios': {exc}") from None
        sc: Scenario = self._cache[key]
        return sc

    def with_base(self, overrides: Mapping[str, Any], *, source: str) -> Sweep:
        """This sweep with ``overrides`` (e.g. a ``--params`` file's) under its own base
        parameters: scenario, then ``overrides``, then ``base_params``, then the combination.
        Validated (raises SweepError naming ``source``)."""
        try:
            extra = [(p, _checked_value(p, v)) for p, v in overrides.items()]
        except ParameterError as exc:
            raise SweepError(f"{source}: {exc}") from None
        merged = dict(extra) | dict(self.base)
        return replace(self, base=tuple(merged.items()), _cache={}).check()

    def combo_params(self, combo: int) -> Params:
        """Defaults + base parameters + combination ``combo`` (what best.yaml exports)."""
        assignment = dict(self.base) | dict(self.combos[combo])
        try:
            return with_values(Params(), assignment)
        except ParameterError as exc:
            raise SweepError(
                f"{self.source}: combination {combo} ({describe(self.combos[combo])}): {exc}"
            ) from None

    def best_params(self, combo: int) -> tuple[Params, str]:
        """The parameters to export for combination ``combo`` and a note on where they
        come from: :meth:`combo_params` when the defaults accept the combination, else the
        first scenario's parameters + base parameters + the combination (what its runs
        used; a scenario may raise a limit the combination needs)."""
        try:
            return self.combo_params(combo), ""
        except SweepError as exc:
            first_error = str(exc)
        overrides = dict(self.base) | dict(self.combos[combo])
        for j in range(len(self.scenarios)):
            sc = self.scenario(j)
            try:
                params = with_values(sc.params, overrides)
            except ParameterError:
                continue
            return params, (
                f"on top of scenario {sc.name}'s parameters (the defaults do not accept "
                f"this combination: {first_error.split(': ', 2)[-1]})"
            )
        raise SweepError(first_error)

    def runs(self) -> list[RunSpec]:
        """Every run, combination-major (then scenario, then repeat); validates everything."""
        cached = self._cache.get("runs")
        if cached is not None:
            return list(cached)
        from planner.sim.simulator import with_seed

        digests = [_scenario_digest(self.scenario(j)) for j in range(len(self.scenarios))]
        specs: list[RunSpec] = []
        for c, assignment in enumerate(self.combos):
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
                top = params.simulation.seed + self.seed_offset + self.repeats - 1
                if top > SEED_MAX:
                    raise SweepError(
                        f"{self.source}: scenario {sc.name}'s simulation.seed "
                        f"{params.simulation.seed} with {self.repeats} repeats would use seeds "
                        f"above {SEED_MAX:,}: lower the seed or 'repeats'"
                    )
                for r in range(self.repeats):
                    seed = params.simulation.seed + self.seed_offset + r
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


def _parse_grid(value: Any, source: str) -> tuple[tuple[str, ...], list[list[Value]]]:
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
    return tuple(paths), lists


def _grid_combos(paths: Sequence[str], lists: Sequence[Sequence[Value]]) -> tuple[Assignment, ...]:
    return tuple(tuple(zip(paths, combo, strict=True)) for combo in itertools.product(*lists))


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


def _parse_sample(value: Any, source: str) -> tuple[dict[str, tuple[float, float]], int, int]:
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
    return ranges, n, seed


def check_size(
    source: str, combos: int, scenarios: int, repeats: int, max_runs: int | None
) -> None:
    """Refuse a sweep of more than ``max_runs`` runs (None: no limit but
    :data:`HARD_MAX_RUNS`), counted before anything is built."""
    total = combos * scenarios * repeats
    what = f"{total:,} runs ({combos:,} combinations x {scenarios} scenarios x {repeats:,} repeats)"
    if total > HARD_MAX_RUNS:
        raise SweepError(
            f"{source}: {what} is more than a sweep can hold ({HARD_MAX_RUNS:,} runs): split "
            "it, use fewer values or repeats, or a 'sample'"
        )
    if max_runs is not None and total > max_runs:
        raise SweepError(
            f"{source}: {what} is more than {max_runs:,}: pass --yes to run them anyway"
        )


def parse_sweep(
    data: Any, *, source: str, base_dir: Path, max_runs: int | None = MAX_RUNS
) -> Sweep:
    """Build and validate a :class:`Sweep` from a parsed mapping (the format: see
    :mod:`planner.tuning.sweep`). More than ``max_runs`` runs (None: only the hard limit
    :data:`HARD_MAX_RUNS`) is refused before any combination is built."""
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
        swept, lists = _parse_grid(data["grid"], source)
        check_size(source, math.prod(len(v) for v in lists), len(scen), repeats, max_runs)
        combos = _grid_combos(swept, lists)
    else:
        ranges, n, sample_seed = _parse_sample(data["sample"], source)
        check_size(source, n, len(scen), repeats, max_runs)
        swept, combos = tuple(ranges), sample_combos(ranges, n, sample_seed)
    rank_by = _parse_rank_by(data["rank_by"], source) if "rank_by" in data else DEFAULT_RANK_BY
    try:
        over = overrides_from_nested(data.get("base_params"), source="base_params")
        base = tuple((p, _checked_value(p, v)) for p, v in over.items())
    except ParameterError as exc:
        raise _err(source, "base_params", str(exc)) from None
    name = data.get("name")
    if name is None:
        name = Path(source).stem or "sweep"
    elif not isinstance(name, str) or not NAME_RE.fullmatch(name.strip()):
        raise _err(
            source,
            "name",
            f"expected a plain file name (letters, digits, '_', '-', '.'; not starting with "
            f"'.'; at most 100 characters), got {name!r}",
        )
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


def load_sweep(path: str | os.PathLike[str], *, max_runs: int | None = MAX_RUNS) -> Sweep:
    """Load and validate a sweep YAML; problems raise SweepError (or ParameterError). More
    than ``max_runs`` runs is refused (see :func:`parse_sweep`)."""
    p = Path(path)
    source = str(p)
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise SweepError(f"{source}: {what}, not a sweep file")
        if st.st_size > MAX_SWEEP_BYTES:
            raise SweepError(f"{source}: {st.st_size:,} bytes is too large for a sweep file")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"{source}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"{source}: cannot read the file ({exc})") from None
    # the one bounded loader: no alias bombs, no deep nesting, no duplicate keys
    data = load_yaml(text, source=source, error=SweepError)
    return parse_sweep(data, source=source, base_dir=p.resolve().parent, max_runs=max_runs)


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
