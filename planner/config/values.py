"""Parameter values: coerce, check, validate the tree, read and change values by name.

Every message names parameters by their canonical ``node.key``; a value given under an alias
adds how it was given (``... (given as 'local_planner.att_gain')``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from planner.config.names import resolve
from planner.config.polygon import (
    check_simple_polygon,
    footprint_points,
    footprint_radii,
    pad_points,
)
from planner.config.tree import BY_ATTR, INFOS, ParamInfo, Params
from planner.errors import ParameterError
from planner.fileio import short_repr

_show = short_repr


def _num(value: float | int) -> str:
    """A number for a message: an int exactly (up to 15 digits), else ``:g``; bounded."""
    if isinstance(value, int):
        if abs(value) < 10**15:
            return str(value)
        return f"{float(value):.6g}" if value.bit_length() < 1000 else short_repr(value)
    return f"{value:g}"


def get_value(params: Params, path: str) -> Any:
    """The value of the parameter ``path`` names (any accepted form but ``dt``)."""
    r = resolve(path)
    if r.convert is not None:
        raise ParameterError(
            f"{r.given!r} is an old name in another unit: read {r.info.path} "
            f"(the Python attribute params.local_planner.dt gives the period)"
        )
    return getattr(getattr(params, r.info.section), r.info.name)


def coerce_value(info: ParamInfo, value: Any) -> Any:
    """Convert ``value`` (a Python value or a CLI string) to the parameter's type, or raise."""
    spec = info.spec
    kind = spec.kind
    where = f"parameter {info.path}"
    if kind is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "1", "yes", "on"):
            return True
        if isinstance(value, str) and value.strip().lower() in ("false", "0", "no", "off"):
            return False
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise ParameterError(f"{where} must be true or false, got {_show(value)}")
    if spec.parse is not None:
        return spec.parse(value, info.path)
    if kind is str:
        if not isinstance(value, str):
            raise ParameterError(
                f"{where} must be one of {list(spec.choices or ())}, got {_show(value)}"
            )
        return value.strip()
    if isinstance(value, bool):
        raise ParameterError(f"{where} must be a number, got {_show(value)}")
    if kind is int and isinstance(value, int):
        return value  # exact, however large (the bounds check names it)
    try:
        num = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{where} must be a number, got {_show(value)}") from None
    except OverflowError:  # an int of hundreds of digits
        raise ParameterError(f"{where} must be a number in range, got {_show(value)}") from None
    if kind is int:
        if not math.isfinite(num):
            raise ParameterError(f"{where} must be a finite integer, got {_show(value)}")
        if num != int(num):
            raise ParameterError(f"{where} must be an integer, got {_show(value)}")
        return int(num)
    return num


def check_value(info: ParamInfo, value: Any) -> list[str]:
    """Problems with one already-coerced value (empty list if fine)."""
    spec = info.spec
    errs: list[str] = []
    where = f"{info.path}"
    if spec.parse is not None:
        if not isinstance(value, str):
            return [f"{where} must be a string, got {_show(value)}"]
        try:
            spec.parse(value, where)
        except ParameterError as exc:
            return [str(exc)]
        return []
    if spec.choices is not None and value not in spec.choices:
        errs.append(f"{where} must be one of {list(spec.choices)}, got {_show(value)}")
        return errs
    if spec.kind is bool and not isinstance(value, bool):
        return [f"{where} must be true or false, got {_show(value)}"]
    if spec.kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            return [f"{where} must be a number, got {_show(value)}"]
        if isinstance(value, float) and not math.isfinite(value):
            return [f"{where} must be a finite number, got {_show(value)}"]
        if spec.kind is int and value != int(value):
            return [f"{where} must be an integer, got {_show(value)}"]
        unit = f" {spec.unit}" if spec.unit else ""
        lo = spec.min if spec.kind is not int or spec.min is None else int(spec.min)
        hi = spec.max if spec.kind is not int or spec.max is None else int(spec.max)
        if lo is not None and value < lo:
            errs.append(f"{where} = {_num(value)}{unit} is below its minimum {_num(lo)}{unit}")
        if hi is not None and value > hi:
            errs.append(f"{where} = {_num(value)}{unit} is above its maximum {_num(hi)}{unit}")
    return errs


def checked_value(info: ParamInfo, value: Any) -> Any:
    """``value`` coerced to the parameter's type (:func:`coerce_value`) and within its bounds
    (:func:`check_value`).

    Raises:
        ParameterError: naming every problem.
    """
    v = coerce_value(info, value)
    errs = check_value(info, v)
    if errs:
        raise ParameterError("; ".join(errs))
    return v


def resolve_value(name: str, value: Any) -> tuple[ParamInfo, Any]:
    """The parameter ``name`` names (any accepted form) and ``value`` checked for it, in its
    unit (``dt`` is converted to ``controller_frequency``).

    Raises:
        ParameterError: an unknown name or a bad value (naming how it was given, if by alias).
    """
    r = resolve(name)
    try:
        v = r.convert(value) if r.convert is not None else value
        return r.info, checked_value(r.info, v)
    except ParameterError as exc:
        if not r.is_alias:
            raise
        given = f"{r.given!r} = {_show(value)}" if r.convert is not None else repr(r.given)
        raise ParameterError(f"{exc} (given as {given})") from None


def _n(attr: str) -> str:
    """The canonical name of the field at ``section.name``."""
    return BY_ATTR[attr].path


def validation_errors(params: Params) -> list[str]:
    """Every problem in the tree: per field (type, NaN, bounds) and across fields."""
    errs: list[str] = []
    for info in INFOS:
        errs.extend(check_value(info, getattr(getattr(params, info.section), info.name)))
    if errs:
        return errs
    rb = params.robot
    lp = params.local_planner
    cm = params.costmap
    fp_name = _n("robot.footprint")
    if footprint_points(rb.footprint):
        try:
            check_simple_polygon(
                pad_points(footprint_points(rb.footprint), rb.footprint_padding),
                f"{fp_name} padded by {_n('robot.footprint_padding')}",
            )
        except ParameterError as exc:
            return [str(exc)]
        r, _ = footprint_radii(rb.footprint, rb.robot_radius, rb.footprint_padding)
        r_name = f"the inscribed radius of {fp_name}"
    else:
        r = rb.robot_radius + rb.footprint_padding
        r_name = _n("robot.robot_radius")
        if rb.footprint_padding > 0.0:
            r_name += f" + {_n('robot.footprint_padding')}"
    if lp.rho0 <= 0.0:
        errs.append(f"{_n('local_planner.rho0')} must be positive")
    if cm.enabled and cm.inflation_radius < r + cm.safety_margin:
        errs.append(
            f"{_n('costmap.inflation_radius')} ({cm.inflation_radius:g} m) must be at least "
            f"{r_name} + {_n('costmap.safety_margin')} "
            f"({r + cm.safety_margin:g} m)"
        )
    if lp.max_speed > params.robot.max_vel_x:
        errs.append(
            f"{_n('local_planner.max_speed')} ({lp.max_speed:g} m/s) exceeds "
            f"{_n('robot.max_vel_x')} ({params.robot.max_vel_x:g} m/s)"
        )
    if params.recovery.stuck_speed >= lp.max_speed:
        errs.append(
            f"{_n('recovery.stuck_speed')} ({params.recovery.stuck_speed:g} m/s) must be below "
            f"{_n('local_planner.max_speed')} ({lp.max_speed:g} m/s), or the robot counts as "
            "stuck at full speed"
        )
    if lp.min_lookahead_dist > lp.max_lookahead_dist:
        errs.append(
            f"{_n('local_planner.min_lookahead_dist')} ({lp.min_lookahead_dist:g} m) must not "
            f"exceed {_n('local_planner.max_lookahead_dist')} ({lp.max_lookahead_dist:g} m)"
        )
    if params.laser.range_min >= params.laser.range_max:
        errs.append(f"{_n('laser.range_min')} must be below {_n('laser.range_max')}")
    if params.laser.angle_min >= params.laser.angle_max:
        errs.append(
            f"{_n('laser.angle_min')} ({params.laser.angle_min:g} rad) must be below "
            f"{_n('laser.angle_max')} ({params.laser.angle_max:g} rad)"
        )
    if lp.rho0 >= params.laser.range_max:
        errs.append(
            f"{_n('local_planner.rho0')} ({lp.rho0:g} m) must be below {_n('laser.range_max')} "
            f"({params.laser.range_max:g} m) or the laser cannot see the repulsion zone"
        )
    return errs


def validate(params: Params) -> Params:
    """Return ``params`` if valid, else raise :class:`ParameterError` listing every problem."""
    errs = validation_errors(params)
    if errs:
        raise ParameterError("invalid parameters: " + "; ".join(errs))
    return params


def with_value(params: Params, path: str, value: Any, *, check: bool = True) -> Params:
    """A copy of ``params`` with one value changed (coerced, and validated with ``check``)."""
    return with_values(params, {path: value}, check=check)


def with_values(params: Params, values: Mapping[str, Any], *, check: bool = True) -> Params:
    """A copy of ``params`` with several values changed, each named in any accepted form
    (``apf_local.att_gain``, ``local_planner.att_gain``, ``att_gain``, ``dt`` ...).

    Raises:
        ParameterError: an unknown name, a bad value, one parameter given twice with two
        values, or (with ``check``) a tree that fails :func:`validate`.
    """
    given: dict[str, tuple[str, Any]] = {}
    by_section: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        info, v = resolve_value(name, value)
        prev = given.get(info.path)
        if prev is not None and prev[1] != v:
            raise ParameterError(
                f"{info.path} is given twice with different values: "
                f"as {_show(prev[0])} ({_show(prev[1])}) and as {_show(name)} ({_show(v)})"
            )
        given[info.path] = (str(name), v)
        by_section.setdefault(info.section, {})[info.name] = v
    changes = {
        sec: dataclasses.replace(getattr(params, sec), **vals) for sec, vals in by_section.items()
    }
    out = dataclasses.replace(params, **changes)
    return validate(out) if check else out
