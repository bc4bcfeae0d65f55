"""Undo / redo of parameter changes and reset to the defaults (per YAML node or all).

Every parameter change that passes validation (a control, *Apply best*, a parameter YAML
import or *Use this scenario's parameters* through :meth:`ParamHistory.set_params`, the
parameters a scenario switch or an opened session brought, :meth:`ParamHistory.record`) is
one step: the values before and after, for the paths that
changed. Undo posts the "before" values, redo the "after" ones (both validated again, like any
change). Resetting a group posts the tree's defaults (:class:`planner.config.params.Params`)
for that node's parameters, as one undoable step.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from typing import Any

from planner.config.params import Params, coerce_value, get_value, iter_params, param_info

MAX_STEPS = 200
#: The reset choices: every parameter, or one YAML node's.
ALL = "all parameters"

SetValues = Callable[[Mapping[str, Any], Any], "Future[Any] | None"]


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except Exception:
        return False


def defaults_for(group: str) -> dict[str, Any]:
    """The default value of every parameter of YAML node ``group`` (:data:`ALL`: all)."""
    d = Params()
    return {
        info.path: get_value(d, info.path)
        for info in iter_params()
        if group == ALL or info.node == group
    }


def diff(before: Params, after: Params) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(old values, new values)`` of every tree parameter that differs (canonical paths)."""
    old: dict[str, Any] = {}
    new: dict[str, Any] = {}
    for info in iter_params():
        a, b = get_value(before, info.path), get_value(after, info.path)
        if not _same(a, b):
            old[info.path], new[info.path] = a, b
    return old, new


def groups() -> tuple[str, ...]:
    """:data:`ALL` then the YAML nodes in tree order."""
    nodes: list[str] = []
    for info in iter_params():
        if info.node not in nodes:
            nodes.append(info.node)
    return (ALL, *nodes)


class ParamHistory:
    """The undo and redo stacks of one studio.

    Args:
        set_values: posts validated changes (:meth:`studio.live_params.LiveParams.set_values`):
            ``set_values(values, client)`` returns the command's future, or None if refused.
        current: the parameters in force.
        notify: ``notify(client, title, body)`` for "nothing to undo" and the like.
    """

    def __init__(
        self,
        set_values: SetValues,
        current: Callable[[], Params],
        notify: Callable[..., object],
    ) -> None:
        self._post = set_values
        self._current = current
        self._notify = notify
        self._lock = threading.Lock()
        self.undo_stack: list[tuple[dict[str, Any], dict[str, Any]]] = []
        self.redo_stack: list[tuple[dict[str, Any], dict[str, Any]]] = []
        self.on_change: Callable[[], object] | None = None

    def _changed(self) -> None:
        if self.on_change is not None:
            self.on_change()

    def set_values(self, values: Mapping[str, Any], client: Any = None) -> Future[Any] | None:
        """Post ``values`` and, if accepted, record one undo step (the redo stack clears)."""
        params = self._current()
        before: dict[str, Any] = {}
        after: dict[str, Any] = {}
        for path, v in values.items():
            try:
                old = get_value(params, path)
                new = coerce_value(param_info(path), v)
            except Exception:  # unknown path or bad value: validation below says it
                continue
            if not _same(old, new):
                before[path], after[path] = old, new
        fut = self._post(values, client)
        if fut is not None and after:
            with self._lock:
                self.undo_stack.append((before, after))
                del self.undo_stack[:-MAX_STEPS]
                self.redo_stack.clear()
            self._changed()
        return fut

    def set_params(self, params: Params, client: Any = None) -> Future[Any] | None:
        """Make ``params`` the parameters in force as one undoable step (only the values that
        differ are posted, validated together). Nothing differs: a finished future."""
        _, new = diff(self._current(), params)
        if not new:
            done: Future[Any] = Future()
            done.set_result(None)
            return done
        return self.set_values(new, client)

    def record(self, before: Params, after: Params) -> bool:
        """Record a change already made elsewhere (a scenario switch, an opened session) as
        one step; False if no parameter differs."""
        old, new = diff(before, after)
        if not new:
            return False
        with self._lock:
            self.undo_stack.append((old, new))
            del self.undo_stack[:-MAX_STEPS]
            self.redo_stack.clear()
        self._changed()
        return True

    def undo(self, client: Any = None) -> Future[Any] | None:
        with self._lock:
            if not self.undo_stack:
                step = None
            else:
                step = self.undo_stack.pop()
        if step is None:
            self._notify(client, "Undo", "nothing to undo")
            return None
        fut = self._post(step[0], client)
        with self._lock:
            if fut is not None:
                self.redo_stack.append(step)
            else:
                self.undo_stack.append(step)
        self._notify(client, "Undo", _describe(step[1], step[0]))
        self._changed()
        return fut

    def redo(self, client: Any = None) -> Future[Any] | None:
        with self._lock:
            step = self.redo_stack.pop() if self.redo_stack else None
        if step is None:
            self._notify(client, "Redo", "nothing to redo")
            return None
        fut = self._post(step[1], client)
        with self._lock:
            if fut is not None:
                self.undo_stack.append(step)
            else:
                self.redo_stack.append(step)
        self._notify(client, "Redo", _describe(step[0], step[1]))
        self._changed()
        return fut

    def reset(self, group: str, client: Any = None) -> Future[Any] | None:
        """Set ``group``'s parameters (a YAML node, or :data:`ALL`) to the tree's defaults."""
        if group not in groups():
            self._notify(client, "Reset to defaults", f"unknown group {group!r}")
            return None
        params = self._current()
        values = {
            p: v for p, v in defaults_for(group).items() if not _same(get_value(params, p), v)
        }
        if not values:
            self._notify(client, "Reset to defaults", f"{group}: already at the defaults")
            return None
        fut = self.set_values(values, client)
        if fut is not None:
            self._notify(
                client, "Reset to defaults", f"{group}: {len(values)} parameter(s) reset (undo: z)"
            )
        return fut

    def summary(self) -> str:
        with self._lock:
            u, r = len(self.undo_stack), len(self.redo_stack)
        return f"{u} change(s) to undo, {r} to redo"


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _describe(frm: Mapping[str, Any], to: Mapping[str, Any]) -> str:
    parts = [f"{p} {_fmt(frm.get(p))} -> {_fmt(to[p])}" for p in list(to)[:4]]
    more = len(to) - 4
    return ", ".join(parts) + (f" and {more} more" if more > 0 else "")
