"""Parameter controls generated from the parameter tree (both studios use them).

One folder per YAML node (``astar_global``, ``inflation_layer``, ``apf_local``,
``simulation``), one control per parameter: checkbox, dropdown, slider or number box,
labelled with the parameter's YAML key, with its bounds, step and a hint (unit, doc, range and
the canonical name ``node.key``). :func:`build_param_controls` builds them and wires a
user's change to a callback; :func:`sync_param_controls` writes parameters back into them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

from planner.config.params import NODE_LOCAL, NODE_SIM, ParamInfo, Params, get_value, iter_params
from studio.quiet import QuietWrites

MAX_SLIDER_STEPS = 10_000
#: A browser's change is committed once its control has been still this long (seconds): the
#: number boxes send every keystroke (typing 0.18 sends 0, 0.1, 0.18), so each partial value
#: validated on its own would be refused and snap the box back under the user's fingers.
COMMIT_DELAY = 0.4
#: After a commit (and once still again), the value in force is sent to every tab, so a box
#: that missed an update (a concurrent change from another tab, a stale revert) shows it.
ECHO_DELAY = 0.5

#: ``on_change(path, value, client)``: a user changed a parameter's control.
OnParamChange = Callable[[str, Any, Any], object]

log = logging.getLogger(__name__)


class Scheduler:
    """Calls ``fn`` once ``delay`` seconds after the last :meth:`schedule` of its key (a
    debounce), on one worker thread that exits when idle."""

    def __init__(self) -> None:
        self._cv = threading.Condition()
        self._due: dict[Any, tuple[float, Callable[[], object]]] = {}
        self._running = False

    def schedule(self, key: Any, delay: float, fn: Callable[[], object]) -> None:
        with self._cv:
            self._due[key] = (time.monotonic() + delay, fn)
            if not self._running:
                self._running = True
                threading.Thread(target=self._run, name="studio-commits", daemon=True).start()
            self._cv.notify()

    def cancel(self, key: Any) -> None:
        with self._cv:
            self._due.pop(key, None)

    def pending(self, key: Any) -> bool:
        with self._cv:
            return key in self._due

    def _run(self) -> None:
        while True:
            with self._cv:
                while True:
                    if not self._due:
                        self._cv.wait(2.0)
                        if not self._due:
                            self._running = False
                            return
                        continue
                    key = min(self._due, key=lambda k: self._due[k][0])
                    t, fn = self._due[key]
                    now = time.monotonic()
                    if t <= now:
                        del self._due[key]
                        break
                    self._cv.wait(t - now)
            try:
                fn()
            except Exception:
                log.exception("a parameter control's commit failed")


def force_show(handle: Any, value: Any) -> None:
    """Send ``value`` to every tab's copy of ``handle`` even if the server already holds it
    (viser sends only changes, so a tab that missed one would keep a stale value), without
    running the control's callbacks."""
    impl: Any = getattr(handle, "_impl", None)  # internal (viser 1.1)
    try:
        from viser._messages import GuiUpdateMessage

        value = type(impl.value)(value)
        impl.value = value
        impl.gui_api._websock_interface.queue_message(GuiUpdateMessage(impl.uuid, {"value": value}))
    except (AttributeError, TypeError, ValueError) as exc:
        log.debug("cannot re-send a control's value: %r", exc)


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
    """The control's label: the parameter's YAML key and its unit (``max_vel_x [m/s]``)."""
    unit = info.spec.unit
    return f"{info.name} [{unit}]" if unit and info.spec.kind is not bool else info.name


def control_kind(info: ParamInfo) -> str:
    """``checkbox``, ``dropdown``, ``slider``, ``number`` or ``text`` (a structured value
    kept as a string, such as ``footprint``) for a parameter."""
    s = info.spec
    if s.kind is bool:
        return "checkbox"
    if s.choices is not None:
        return "dropdown"
    if s.kind is str:
        return "text"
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
    """One parameter's control. ``scheduler`` debounces the browser's changes to it (see
    :data:`COMMIT_DELAY`); :attr:`busy` while a change waits to be committed."""

    info: ParamInfo
    handle: Any
    kind: str
    scheduler: Scheduler = field(default_factory=Scheduler)

    @property
    def busy(self) -> bool:
        return self.scheduler.pending(("commit", self.info.path))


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
    if kind == "text":
        return gui.add_text(label, initial_value=str(value), hint=hint)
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
    gui: Any,
    info: ParamInfo,
    value: Any,
    on_change: OnParamChange,
    quiet: QuietWrites,
    *,
    scheduler: Scheduler | None = None,
    value_in_force: Callable[[str], Any] | None = None,
) -> ParamControl:
    """One parameter's control; a user's change calls ``on_change(info.path, value, client)``
    (writes marked by ``quiet`` do not). A browser's change is committed once the control has
    been still for :data:`COMMIT_DELAY` (only the last value counts, the partial values typed
    on the way never reach ``on_change``); :data:`ECHO_DELAY` later every tab is sent
    ``value_in_force(path)`` (default: the control's server-side value). A change made on
    the server (``handle.value = ...``, ``event.client`` None) is handled at once."""
    h = make_param_handle(gui, info, value)
    ctl = ParamControl(info, h, control_kind(info), scheduler or Scheduler())
    path = info.path
    lock = threading.Lock()
    latest: list[Any] = [None, None]  # value, client

    def echo() -> None:
        if ctl.busy:
            return
        v = value_in_force(path) if value_in_force is not None else h.value
        force_show(h, control_value(info, v))

    def commit() -> None:
        with lock:
            v, client = latest
        try:
            on_change(path, v, client)
        finally:
            ctl.scheduler.schedule(("echo", path), ECHO_DELAY, echo)

    @h.on_update
    def _(event: Any) -> None:
        if quiet.active:
            return
        if event.client is None:
            on_change(path, event.target.value, event.client)
            return
        with lock:
            latest[0], latest[1] = event.target.value, event.client
        ctl.scheduler.cancel(("echo", path))
        ctl.scheduler.schedule(("commit", path), COMMIT_DELAY, commit)

    return ctl


def build_param_controls(
    gui: Any,
    params: Params,
    on_change: OnParamChange,
    *,
    quiet: QuietWrites,
    nodes: Collection[str] | None = None,
    value_in_force: Callable[[str], Any] | None = None,
) -> dict[str, ParamControl]:
    """The parameter folders (in the current GUI container): one per YAML node (every node,
    or those in ``nodes``), titled with the node's name (``apf_local`` open), one control per
    parameter showing its value in ``params``. Returns path (``node.key``) -> control.
    Browser changes are debounced and echoed (:func:`add_param_control`, one worker thread
    for all controls)."""
    scheduler = Scheduler()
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
            controls[info.path] = add_param_control(
                gui,
                info,
                value,
                on_change,
                quiet,
                scheduler=scheduler,
                value_in_force=value_in_force,
            )
    return controls


def sync_param_controls(
    controls: Mapping[str, ParamControl],
    params: Params,
    quiet: QuietWrites,
    *,
    skip: Collection[str] = frozenset(),
) -> None:
    """Write ``params`` into every control that differs (except those in ``skip`` and those
    with a browser's change waiting to be committed: the user is typing there)."""
    with quiet.writing():
        for path, ctl in controls.items():
            if path in skip or ctl.busy:
                continue
            want = control_value(ctl.info, get_value(params, path))
            if ctl.handle.value != want:
                ctl.handle.value = want


def show_param_value(ctl: ParamControl, value: Any, quiet: QuietWrites) -> None:
    """Put ``value`` into a parameter's control (a studio write, e.g. a revert)."""
    quiet.set(ctl.handle, control_value(ctl.info, value))
