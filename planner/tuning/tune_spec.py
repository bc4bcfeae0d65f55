"""The tuning spec: a tune YAML parsed and validated into a :class:`TuneSpec`.

A tuning study searches a *space* of parameters with Optuna instead of a grid. Its file
shares the sweep file's vocabulary (scenario paths relative to the file, ``repeats``,
``base_params``, parameter names in any form ``--set`` takes, ``rank_by`` metrics)::

    name: seed_tune                      # optional, a plain file name; default: the stem
    scenarios: [../scenarios/house.yaml, ../scenarios/u_trap.yaml]   # the tuning suite
    repeats: 2                           # seeds: each scenario's seed + 0 .. repeats-1
    held_out: [../scenarios/corridor.yaml]   # optional: scored once at the end
    held_out_repeats: 2                  # default: repeats
    held_out_seed_offset: 0              # held-out seeds: seed + offset + 0 .. n-1
    space:
      apf_local.att_gain: {low: 0.5, high: 3.0}          # float, linear
      apf_local.rep_gain: {low: 2.0, high: 20.0, log: true}
      astar_global.weight: {low: 1.0, high: 1.5, step: 0.05}
      stuck_patience: {low: 5, high: 40}                 # an int parameter: integers
      astar_global.heuristic: [euclidean, octile]        # choices (categorical)
      use_lowpass: [true, false]                         # a switch of the fixes
    objective: lexicographic             # default; or {rank_by: [...]}, {weights: {...}},
                                         # multi, barn or {barn: {reference_lengths: {...}}}
    clearance_floor: 0.02                # m: a run closer to an obstacle counts as failed
    sampler: tpe                         # tpe (default), random or nsga2
    seed: 0                              # the sampler's seed
    startup_trials: 8                    # random trials before TPE models the space
    pruner: median                       # median (default) or none
    prune_after: 2                       # scenarios a trial runs before it may be pruned
    start_at_reference: true             # trial 0 = the defaults (when inside the space)
    base_params: {apf_local: {max_speed: 0.25}}

Objectives (all computed after the clearance floor, see :mod:`planner.tuning.objective`):

* ``lexicographic`` (default): success rate first, then mean time to goal; the same as
  ``{rank_by: [-success_rate, time_to_goal_mean]}``.
* ``{rank_by: [...]}``: any sweep ranking (``-`` = larger is better), first key first.
* ``{weights: {metric: weight, ...}}``: maximise the weighted sum of summary metrics
  (e.g. ``{success_rate: 10, time_to_goal_mean: -0.1, min_clearance_mean: 5}``).
* ``multi``: three objectives (success rate up, time to goal down, mean minimum clearance
  up); the result is the Pareto front. No pruning (Optuna prunes single objectives only).
* ``barn``: the BARN Challenge's metric, averaged over the runs: ``success * OT / clip(T,
  2 OT, 8 OT)`` with ``OT`` = a reference path length / 2 m/s, as ``bench nav`` scores
  (at most 0.5). ``{barn: {reference_lengths: {scenario name: metres}}}`` gives the
  reference lengths (``bench tune --nav`` passes its worlds'); a scenario without one
  takes its run's first plan length (``path_length``).

A range outside a parameter's bounds, an unknown name, an empty suite, a held-out run
(scenario and seed) that is also a tuning run: :class:`TuneError`, one line.
"""

from __future__ import annotations

import hashlib
import math
import os
import stat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from planner.config.params import (
    Params,
    did_you_mean,
    get_value,
    overrides_from_nested,
    param_info,
    with_values,
)
from planner.errors import ParameterError
from planner.fileio import load_yaml, short_repr
from planner.tuning.spec import (
    MAX_SWEEP_BYTES,
    NAME_RE,
    RANK_METRICS,
    Assignment,
    Sweep,
    SweepError,
    Value,
    _checked_value,
    _parse_rank_by,
    _str_list,
    _swept_param,
)


class TuneError(SweepError):
    """A tuning spec, its search space or its options are invalid."""


TUNE_KEYS = (
    "name",
    "description",
    "scenarios",
    "repeats",
    "held_out",
    "held_out_repeats",
    "held_out_seed_offset",
    "space",
    "objective",
    "clearance_floor",
    "sampler",
    "seed",
    "startup_trials",
    "pruner",
    "prune_after",
    "start_at_reference",
    "base_params",
)
RANGE_KEYS = ("low", "high", "log", "step")
SAMPLERS = ("tpe", "random", "nsga2")
PRUNERS = ("median", "none")
LEXICOGRAPHIC = ("-success_rate", "time_to_goal_mean")
#: The three objectives of ``objective: multi`` and their directions.
MULTI_OBJECTIVES = (
    ("success_rate", "maximize"),
    ("time_to_goal_mean", "minimize"),
    ("min_clearance_mean", "maximize"),
)
DEFAULT_CLEARANCE_FLOOR = 0.02
#: The most trials one ``tune`` command runs.
MAX_TRIALS = 100_000


@dataclass(frozen=True)
class Dimension:
    """One searched parameter: a float or int range (``log``, ``step``) or ``choices``."""

    path: str
    kind: Literal["float", "int", "choice"]
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    step: float | None = None
    choices: tuple[Value, ...] = ()

    def describe(self) -> str:
        if self.kind == "choice":
            return f"{self.path} in {{{', '.join(str(c) for c in self.choices)}}}"
        scale = ", log" if self.log else ""
        step = f", step {self.step:g}" if self.step else ""
        return f"{self.path} in [{self.low:g}, {self.high:g}] ({self.kind}{scale}{step})"


@dataclass(frozen=True)
class Objective:
    """What a trial maximises: ``kind`` "rank" (lexicographic-like over ``rank_by``),
    "weights" (a weighted sum) or "multi" (:data:`MULTI_OBJECTIVES`)."""

    kind: Literal["rank", "weights", "multi", "barn"] = "rank"
    rank_by: tuple[str, ...] = LEXICOGRAPHIC
    weights: tuple[tuple[str, float], ...] = ()
    #: ``barn``: (scenario name, reference path length in m); others: their first plan's
    reference_lengths: tuple[tuple[str, float], ...] = ()

    @property
    def directions(self) -> list[str]:
        if self.kind == "multi":
            return [d for _, d in MULTI_OBJECTIVES]
        return ["maximize"]

    def describe(self) -> str:
        if self.kind == "multi":
            return "multi-objective: " + ", ".join(
                f"{m} ({'up' if d == 'maximize' else 'down'})" for m, d in MULTI_OBJECTIVES
            )
        if self.kind == "weights":
            return "weighted score: " + " + ".join(f"{w:g} x {m}" for m, w in self.weights)
        if self.kind == "barn":
            # the lengths' digest: a resumed study must not mix scores of other lengths
            digest = hashlib.sha256(repr(sorted(self.reference_lengths)).encode()).hexdigest()
            ref = (
                f"reference lengths of {len(self.reference_lengths)} scenarios "
                f"(digest {digest[:8]})"
                if self.reference_lengths
                else "the first plan's length"
            )
            return f"BARN metric: mean of success x OT / clip(T, 2 OT, 8 OT), OT from {ref}"
        return "lexicographic-like: " + ", ".join(self.rank_by)


@dataclass(frozen=True, eq=False)
class TuneSpec:
    """A loaded tuning spec: ``tuning`` and ``held_out`` are sweeps without combinations
    (the study gives each trial its own: :meth:`trial_sweep`)."""

    name: str
    tuning: Sweep
    held_out: Sweep | None
    space: tuple[Dimension, ...]
    objective: Objective = field(default_factory=Objective)
    clearance_floor: float = DEFAULT_CLEARANCE_FLOOR
    sampler: str = "tpe"
    seed: int = 0
    startup_trials: int = 8
    pruner: str = "median"
    prune_after: int = 2
    #: Trial 0 of a new study is the reference values when the space holds them.
    start_at_reference: bool = True
    description: str = ""
    source: str = "<tune>"
    #: The values the study compares against (the defaults + base_params, or the studio's
    #: current values) and what to call them.
    reference: Assignment = ()
    reference_label: str = "defaults"

    @property
    def swept(self) -> tuple[str, ...]:
        return tuple(d.path for d in self.space)

    @property
    def runs_per_trial(self) -> int:
        return len(self.tuning.scenarios) * self.tuning.repeats

    def trial_sweep(self, assignment: Assignment) -> Sweep:
        """The tuning suite with one combination (raises :class:`SweepError` if a scenario's
        parameters reject it); scenarios are loaded once for all trials."""
        return _with_combos(self.tuning, (assignment,))

    def held_out_sweep(self, assignments: Sequence[Assignment]) -> Sweep | None:
        """The held-out suite with these combinations (None without held-out scenarios)."""
        if self.held_out is None:
            return None
        return _with_combos(self.held_out, tuple(assignments))

    def in_space(self, values: Assignment) -> bool:
        """Whether every searched parameter's value in ``values`` lies in its dimension."""
        v = dict(values)
        for d in self.space:
            x = v.get(d.path)
            if d.kind == "choice":
                if x not in d.choices:
                    return False
            elif x is None or isinstance(x, bool) or not d.low <= float(x) <= d.high:
                return False
            elif (
                d.step is not None
                and abs((float(x) - d.low) / d.step - round((float(x) - d.low) / d.step)) > 1e-9
            ):
                return False
        return True

    def defaults(self) -> Params:
        """Defaults + ``base_params`` (what best.yaml starts from)."""
        return with_values(Params(), dict(self.tuning.base))


def _with_combos(base: Sweep, combos: tuple[Assignment, ...]) -> Sweep:
    shared = {k: v for k, v in base._cache.items() if k.startswith("scenario:")}
    sw = replace(base, combos=combos, _cache=shared)
    base._cache.update(shared)
    return sw


def _err(source: str, key: str, problem: str) -> TuneError:
    return TuneError(f"{source}: key '{key}': {problem}")


def _number(source: str, key: str, v: Any) -> float:
    try:
        ok = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(float(v))
    except OverflowError:  # an int beyond float's range
        ok = False
    if not ok:
        raise _err(source, key, f"expected a number, got {short_repr(v)}")
    return float(v)


def _parse_dimension(source: str, raw_key: Any, raw: Any, seen: Sequence[str]) -> Dimension:
    key = f"space.{raw_key}"
    try:
        path = _swept_param(source, key, raw_key, seen)
    except SweepError as exc:
        raise TuneError(str(exc)) from None
    info = param_info(path)
    spec = info.spec
    if isinstance(raw, list):
        if len(raw) < 2:
            raise _err(source, key, "expected at least two choices")
        vals: list[Value] = []
        for v in raw:
            try:
                cv = _checked_value(path, v)
            except ParameterError as exc:
                raise _err(source, key, str(exc)) from None
            if cv in vals:
                raise _err(source, key, f"choice {v!r} is listed twice")
            vals.append(cv)
        return Dimension(path, "choice", choices=tuple(vals))
    if not isinstance(raw, Mapping):
        raise _err(source, key, f"expected {{low: .., high: ..}} or a list of choices, got {raw!r}")
    for k in raw:
        if k not in RANGE_KEYS:
            hint = did_you_mean(str(k), RANGE_KEYS, n=1)
            raise _err(source, f"{key}.{k}", f"unknown key{hint}; known keys: low, high, log, step")
    if spec.kind not in (int, float) or spec.choices is not None:
        raise _err(source, key, f"{path} is not numeric: give a list of choices instead")
    if "low" not in raw or "high" not in raw:
        raise _err(source, key, "a range needs both low and high")
    lo, hi = _number(source, f"{key}.low", raw["low"]), _number(source, f"{key}.high", raw["high"])
    for what, v in (("low", lo), ("high", hi)):
        if spec.min is not None and v < spec.min:
            raise _err(source, key, f"{what} {v:g} is below {path}'s minimum {spec.min:g}")
        if spec.max is not None and v > spec.max:
            raise _err(source, key, f"{what} {v:g} is above {path}'s maximum {spec.max:g}")
    if lo >= hi:
        raise _err(source, key, f"low {lo:g} must be below high {hi:g}")
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise _err(source, f"{key}.log", f"expected true or false, got {log!r}")
    if log and lo <= 0:
        raise _err(source, key, f"a log range needs low > 0, got {lo:g}")
    step = raw.get("step")
    if step is not None:
        step = _number(source, f"{key}.step", step)
        if step <= 0 or step > hi - lo:
            raise _err(source, f"{key}.step", f"expected 0 < step <= high - low, got {step:g}")
        if log:
            raise _err(source, key, "log and step cannot be combined")
    kind: Literal["float", "int"] = "int" if spec.kind is int else "float"
    if kind == "int":
        if lo != int(lo) or hi != int(hi) or (step is not None and step != int(step)):
            raise _err(source, key, f"{path} is an integer: low, high and step must be whole")
        if spec.min is not None:
            lo = max(lo, math.ceil(spec.min))
    return Dimension(path, kind, low=lo, high=hi, log=log, step=step)


def _parse_objective(source: str, raw: Any) -> Objective:
    if raw is None or raw == "lexicographic":
        return Objective()
    if raw == "multi":
        return Objective(kind="multi")
    if raw == "barn":
        return Objective(kind="barn")
    if isinstance(raw, Mapping) and len(raw) == 1 and "barn" in raw:
        opts = raw["barn"]
        if opts is None:
            return Objective(kind="barn")
        if not isinstance(opts, Mapping) or set(opts) - {"reference_lengths"}:
            raise _err(source, "objective.barn", "expected {reference_lengths: {name: metres}}")
        lengths = opts.get("reference_lengths", {})
        if lengths is None:
            lengths = {}
        if not isinstance(lengths, Mapping):
            raise _err(
                source, "objective.barn.reference_lengths", "expected a mapping of name: metres"
            )
        refs: list[tuple[str, float]] = []
        for name, v in lengths.items():
            key = f"objective.barn.reference_lengths.{name}"
            length = _number(source, key, v)  # finite
            if length <= 0:
                raise _err(source, key, f"expected a length > 0 m, got {v!r}")
            refs.append((str(name), length))
        return Objective(kind="barn", reference_lengths=tuple(refs))
    if isinstance(raw, Mapping) and len(raw) == 1 and "rank_by" in raw:
        try:
            return Objective(kind="rank", rank_by=_parse_rank_by(raw["rank_by"], source))
        except SweepError as exc:
            raise TuneError(str(exc).replace("'rank_by'", "'objective.rank_by'")) from None
    if isinstance(raw, Mapping) and len(raw) == 1 and "weights" in raw:
        w = raw["weights"]
        if not isinstance(w, Mapping) or not w:
            raise _err(source, "objective.weights", "expected a mapping of metric: weight")
        out: list[tuple[str, float]] = []
        for m, v in w.items():
            if m not in RANK_METRICS:
                hint = did_you_mean(str(m), RANK_METRICS)
                raise _err(source, f"objective.weights.{m}", f"unknown metric {m!r}{hint}")
            out.append((str(m), _number(source, f"objective.weights.{m}", v)))
        return Objective(kind="weights", weights=tuple(out))
    raise _err(
        source,
        "objective",
        "expected lexicographic, multi, barn, {rank_by: [...]}, {weights: {...}} or "
        f"{{barn: {{reference_lengths: {{...}}}}}}, got {raw!r}",
    )


def _int_key(source: str, data: Mapping[str, Any], key: str, default: int, lo: int) -> int:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        kind = "positive" if lo == 1 else "non-negative"
        raise _err(source, key, f"expected a {kind} integer, got {v!r}")
    return v


def _choice_key(source: str, data: Mapping[str, Any], key: str, options: Sequence[str]) -> str:
    v = data.get(key, options[0])
    if v not in options:
        raise _err(source, key, f"expected one of {', '.join(options)}, got {v!r}")
    return str(v)


def parse_tune(data: Any, *, source: str, base_dir: Path) -> TuneSpec:
    """Build and validate a :class:`TuneSpec` from a parsed mapping (the format: see this
    module). Every scenario is loaded and the defaults are checked on it."""
    if not isinstance(data, Mapping):
        raise TuneError(f"{source}: a tuning spec must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in TUNE_KEYS:
            hint = did_you_mean(str(key), TUNE_KEYS, n=1)
            raise _err(source, str(key), f"unknown key{hint}; known keys: {', '.join(TUNE_KEYS)}")
    if "scenarios" not in data:
        raise _err(source, "scenarios", "missing (the tuning suite)")
    try:
        tuning_paths = _str_list(data["scenarios"], source, "scenarios")
        held_paths = (
            _str_list(data["held_out"], source, "held_out")
            if data.get("held_out") not in (None, [])
            else []
        )
    except SweepError as exc:
        raise TuneError(str(exc)) from None
    scen = tuple((base_dir / p).resolve() for p in tuning_paths)
    held = tuple((base_dir / p).resolve() for p in held_paths)
    for what, paths in (("scenarios", scen), ("held_out", held)):
        if len(set(paths)) != len(paths):
            raise _err(source, what, "a scenario is listed twice")
    repeats = _int_key(source, data, "repeats", 1, 1)
    held_repeats = _int_key(source, data, "held_out_repeats", repeats, 1)
    held_offset = _int_key(source, data, "held_out_seed_offset", 0, 0)
    if "space" not in data:
        raise _err(source, "space", "missing (the parameters to tune)")
    raw_space = data["space"]
    if not isinstance(raw_space, Mapping) or not raw_space:
        raise _err(source, "space", "expected a mapping of parameter: {low, high} or [choices]")
    dims: list[Dimension] = []
    for raw_key, raw in raw_space.items():
        dims.append(_parse_dimension(source, raw_key, raw, [d.path for d in dims]))
    objective = _parse_objective(source, data.get("objective"))
    floor = data.get("clearance_floor", DEFAULT_CLEARANCE_FLOOR)
    floor = _number(source, "clearance_floor", floor)
    if floor < 0:
        raise _err(source, "clearance_floor", f"expected a distance >= 0 m, got {floor:g}")
    sampler = _choice_key(source, data, "sampler", SAMPLERS)
    pruner = _choice_key(source, data, "pruner", PRUNERS)
    seed = _int_key(source, data, "seed", 0, 0)
    startup = _int_key(source, data, "startup_trials", 8, 1)
    prune_after = _int_key(source, data, "prune_after", 2, 1)
    start_ref = data.get("start_at_reference", True)
    if not isinstance(start_ref, bool):
        raise _err(source, "start_at_reference", f"expected true or false, got {start_ref!r}")
    try:
        over = overrides_from_nested(data.get("base_params"), source="base_params")
        base = tuple((p, _checked_value(p, v)) for p, v in over.items())
    except ParameterError as exc:
        raise _err(source, "base_params", str(exc)) from None
    tuned = {d.path for d in dims}
    for p, _ in base:
        if p in tuned:
            raise _err(source, "base_params", f"{p} is also in the space")
    name = data.get("name")
    if name is None:
        name = Path(source).stem or "tune"
    elif not isinstance(name, str) or not NAME_RE.fullmatch(name.strip()):
        raise _err(source, "name", f"expected a plain file name, got {name!r}")
    tuning = Sweep(
        name=str(name).strip(),
        scenarios=scen,
        swept=tuple(d.path for d in dims),
        combos=((),),
        repeats=repeats,
        base=base,
        source=source,
    )
    held_out = (
        Sweep(
            name=f"{str(name).strip()}-held_out",
            scenarios=held,
            swept=tuple(d.path for d in dims),
            combos=((),),
            repeats=held_repeats,
            base=base,
            source=source,
            seed_offset=held_offset,
        )
        if held
        else None
    )
    spec = TuneSpec(
        name=str(name).strip(),
        tuning=tuning,
        held_out=held_out,
        space=tuple(dims),
        objective=objective,
        clearance_floor=floor,
        sampler=sampler,
        seed=seed,
        startup_trials=startup,
        pruner=pruner,
        prune_after=prune_after,
        start_at_reference=start_ref,
        description=str(data.get("description") or ""),
        source=source,
    )
    try:
        ref = spec.defaults()
    except ParameterError as exc:
        raise _err(source, "base_params", str(exc)) from None
    spec = replace(spec, reference=tuple((d.path, get_value(ref, d.path)) for d in dims))
    return check_spec(spec)


def check_spec(spec: TuneSpec) -> TuneSpec:
    """Load every scenario, check the defaults on each and that no held-out run (scenario
    and seed) is a tuning run; returns ``spec``. Raises :class:`TuneError`."""
    try:
        tuning_runs = spec.tuning.runs()
        held_runs = spec.held_out.runs() if spec.held_out is not None else []
    except SweepError as exc:
        raise TuneError(str(exc)) from None
    used = {(r.scenario_path, r.seed) for r in tuning_runs}
    names = {r.scenario for r in (*tuning_runs, *held_runs)}
    for name, _ in spec.objective.reference_lengths:
        if name not in names:
            hint = did_you_mean(name, sorted(names), n=1)
            raise TuneError(
                f"{spec.source}: key 'objective.barn.reference_lengths': no scenario named "
                f"{name!r} in the suite{hint}"
            )
    for r in held_runs:
        if (r.scenario_path, r.seed) in used:
            raise TuneError(
                f"{spec.source}: key 'held_out': scenario {r.scenario} seed {r.seed} is also a "
                "tuning run (held-out runs must be unseen: another scenario or "
                "held_out_seed_offset >= repeats)"
            )
    return spec


def load_tune(path: str | os.PathLike[str]) -> TuneSpec:
    """Load and validate a tuning spec YAML (:class:`TuneError` for any problem)."""
    p = Path(path)
    source = str(p)
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            raise TuneError(f"{source}: not a regular file, not a tuning spec")
        if st.st_size > MAX_SWEEP_BYTES:
            raise TuneError(f"{source}: {st.st_size:,} bytes is too large for a tuning spec")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TuneError(f"{source}: no such tuning spec") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TuneError(f"{source}: cannot read the file ({exc})") from None
    data = load_yaml(text, source=source, error=TuneError)
    return parse_tune(data, source=source, base_dir=p.resolve().parent)


def spec_around(
    params: Params,
    scenario_path: str | os.PathLike[str],
    *,
    names: Sequence[str],
    spread: float = 0.5,
    repeats: int = 2,
    held_out_repeats: int = 2,
    objective: Objective | None = None,
    seed: int = 0,
) -> TuneSpec:
    """A study for the studio: each named parameter searched around its current value
    (numbers in ``[v / (1 + spread), v * (1 + spread)]`` clipped to the bounds, log scale
    for positive floats; switches and choices all values) on one scenario, ``params`` as
    the base; held out: the same scenario with the next ``held_out_repeats`` seeds."""
    from planner.config.params import iter_params
    from planner.tuning.spec import resolve_param_name

    if not names:
        raise TuneError("choose at least one parameter to tune")
    if not (math.isfinite(spread) and spread > 0):
        raise TuneError(f"the spread must be positive, got {spread!r}")
    dims: list[Dimension] = []
    for n in names:
        path = resolve_param_name(n)
        if path == "simulation.seed":
            raise TuneError("the seed cannot be tuned")
        if path in [d.path for d in dims]:
            continue
        s = param_info(path).spec
        cur = get_value(params, path)
        if s.kind is bool:
            dims.append(Dimension(path, "choice", choices=(False, True)))
            continue
        if s.choices is not None:
            dims.append(Dimension(path, "choice", choices=tuple(s.choices)))
            continue
        v = float(cur)
        if v > 0:
            lo, hi = v / (1 + spread), v * (1 + spread)
        else:
            d = spread * (s.step or 1.0) * 10
            lo, hi = v - d, v + d
        if s.min is not None:
            lo = max(lo, s.min)
        if s.max is not None:
            hi = min(hi, s.max)
        if s.kind is int:
            lo, hi = float(math.ceil(lo)), float(math.floor(hi))
            if hi - lo < 1:
                raise TuneError(f"{path} has no room to search around {cur}")
            dims.append(Dimension(path, "int", low=lo, high=hi))
        else:
            lo, hi = float(f"{lo:.6g}"), float(f"{hi:.6g}")
            if not hi > lo:
                raise TuneError(f"{path} has no room to search around {cur:g}")
            dims.append(Dimension(path, "float", low=lo, high=hi, log=lo > 0))
    tuned = {d.path for d in dims}
    base = tuple(
        (i.path, get_value(params, i.path))
        for i in iter_params()
        if i.path not in tuned and i.path != "simulation.seed"
    )
    sc_path = Path(scenario_path).resolve()
    name = f"autotune_{sc_path.stem}"
    common: dict[str, Any] = dict(
        scenarios=(sc_path,),
        swept=tuple(d.path for d in dims),
        combos=((),),
        base=base,
        source=name,
    )
    spec = TuneSpec(
        name=name,
        tuning=Sweep(name=name, repeats=repeats, **common),
        held_out=Sweep(
            name=f"{name}-held_out", repeats=held_out_repeats, seed_offset=repeats, **common
        ),
        space=tuple(dims),
        objective=objective or Objective(),
        seed=seed,
        startup_trials=4,
        source=name,
        reference=tuple((d.path, get_value(params, d.path)) for d in dims),
        reference_label="current",
    )
    return check_spec(spec)
