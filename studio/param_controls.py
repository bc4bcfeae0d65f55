"""Parameter controls generated from the parameter tree (both studios use them).

One folder per YAML node (``astar_global``, ``inflation_layer``, ``apf_local``,
``simulation``), one control per parameter: checkbox, dropdown, slider or number box,
labelled with the parameter's YAML key, with its bounds, step and a hint (unit, doc, range and
the canonical name ``node.key``). :func:`build_param_controls` builds them and wires a
user's change to a callback; :func:`sync_param_controls` writes parameters back into them.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

from planner.config.params import NODE_LOCAL, NODE_SIM, ParamInfo, Params, get_value, iter_params
from studio.quiet import QuietWrites

MAX_SLIDER_STEPS = 10_000

#: ``on_change(path, value, client)``: a user changed a parameter's control.
OnParamChange = Callable[[str, Any, Any], object]


def _fmt(x: float) -> str:
    return f"{x:g}"


def param_hint(info: ParamInfo) -> str:
    s = info.spec
    parts = [f"[{s.unit}] {s.doc}" if s.unit else s.doc]
    if s.choices is not None:
        parts.append("one of " + ", ".join(str(c) for c in s.choices))
    elif s.min is not None and s.max is not None:
        parts.append(f"range {_fmt(s.min)} .. {_fmt(s.max)}")
    if info.node == NODE_SIM:
        parts.append(f"({info.path}; simulation only, not in the robot's file)")
    else:
        parts.append(f"({info.path}; on ROS /{info.node}/{info.key})")
    return " ".join(parts)


def param_label(info: ParamInfo) -> str:
    """The control's label: the parameter's YAML key (the unit is in the hint)."""
    return info.name


def control_kind(info: ParamInfo) -> str:
    """``checkbox``, ``dropdown``, ``slider`` or ``number`` for a parameter."""
    s = info.spec
    if s.kind is bool:
        return "checkbox"
    if s.choices is not None:
        return "dropdown"
    if s.min is not None and s.max is not None and s.step:
        if (s.max - s.min) / s.step <= MAX_SLIDER_STEPS:
            return "slider"
    return "number"


def control_value(info: ParamInfo, value: Any) -> Any:
    """A parameter value as its control holds it (dropdowns hold strings, floats stay
    floats)."""
    if info.spec.choices is not None and info.spec.kind is not bool:
        return str(value)
    if info.spec.kind is float:
        return float(value)
    return value


@dataclass
class ParamControl:
    info: ParamInfo
    handle: Any
    kind: str


def make_param_handle(gui: Any, info: ParamInfo, value: Any) -> Any:
    """The GUI control for one parameter: checkbox, dropdown, slider or number box, with the
    label, hint, bounds and step from the parameter tree (ints stay ints, floats floats)."""
    s = info.spec
    kind = control_kind(info)
    label, hint = param_label(info), param_hint(info)
    if kind == "checkbox":
        return gui.add_checkbox(label, bool(value), hint=hint)
    if kind == "dropdown":
        opts = tuple(str(c) for c in (s.choices or ()))
        return gui.add_dropdown(label, opts, initial_value=str(value), hint=hint)
    num: Any = int if s.kind is int else float
    if kind == "slider":
        assert s.min is not None and s.max is not None and s.step is not None
        return gui.add_slider(
            label,
            min=num(s.min),
            max=num(s.max),
            step=num(s.step),
            initial_value=num(value),
            hint=hint,
        )
    step = 1 if s.kind is int else s.step
    return gui.add_number(label, num(value), min=s.min, max=s.max, step=step, hint=hint)


def add_param_control(
    gui: Any, info: ParamInfo, value: Any, on_change: OnParamChange, quiet: QuietWrites
) -> ParamControl:
    """One parameter's control; a user's change calls ``on_change(info.path, value, client)``
    (writes marked by ``quiet`` do not)."""
    h = make_param_handle(gui, info, value)
    ctl = ParamControl(info, h, control_kind(info))

    @h.on_update
    def _(event: Any) -> None:
        if quiet.active:
            return
        on_change(info.path, event.target.value, event.client)

    return ctl


def build_param_controls(
    gui: Any,
    params: Params,
    on_change: OnParamChange,
    *,
    quiet: QuietWrites,
    nodes: Collection[str] | None = None,
) -> dict[str, ParamControl]:
    """The parameter folders (in the current GUI container): one per YAML node (every node,
    or those in ``nodes``), titled with the node's name (``apf_local`` open), one control per
    parameter showing its value in ``params``. Returns path (``node.key``) -> control."""
    controls: dict[str, ParamControl] = {}
    folders: dict[str, Any] = {}
    for info in iter_params():
        if nodes is not None and info.node not in nodes:
            continue
        if info.node not in folders:
            folders[info.node] = gui.add_folder(
                info.node, expand_by_default=info.node == NODE_LOCAL
            )
        with folders[info.node]:
            value = get_value(params, info.path)
            controls[info.path] = add_param_control(gui, info, value, on_change, quiet)
    return controls


def sync_param_controls(
    controls: Mapping[str, ParamControl],
    params: Params,
    quiet: QuietWrites,
    *,
    skip: Collection[str] = frozenset(),
) -> None:
    """Write ``params`` into every control that differs (except those in ``skip``)."""
    with quiet.writing():
        for path, ctl in controls.items():
            if path in skip:
                continue
            want = control_value(ctl.info, get_value(params, path))
            if ctl.handle.value != want:
                ctl.handle.value = want


def show_param_value(ctl: ParamControl, value: Any, quiet: QuietWrites) -> None:
    """Put ``value`` into a parameter's control (a studio write, e.g. a revert)."""
    quiet.set(ctl.handle, control_value(ctl.info, value))
