"""dynamic_reconfigure for the nodes, generated from the parameter tree (no .cfg file).

:func:`config_type` builds, for one tree node (``astar_global``, ``inflation_layer``,
``apf_local``, ``simulation``), the description a ``dynamic_reconfigure`` generator would
write: every parameter with its type (``double``, ``int``, ``bool``, ``str``), default, bounds,
description (the tree's doc and unit), an enum edit method for parameters with choices, and
one group per section of the tree. :class:`Reconfigure` serves it with Debian's
``dynamic_reconfigure.server.Server`` (so ``dynparam set /apf_local max_speed 0.1``,
``dynparam get`` and rqt_reconfigure work) and validates every change with the tree:
a value out of range, of the wrong type or against a cross-field rule is refused, the tree's
message is logged and the previous value stays (the server does not clamp, the tree decides).
A node also follows the servers it does not host (their latched ``parameter_updates``), so
``astar_global`` sees ``apf_local/robot_radius`` change and ``apf_local`` sees
``inflation_layer`` change.

Servers per node: ``astar_global`` hosts ``/astar_global``, ``/inflation_layer`` and
``/obstacle_layer``,
``apf_local`` hosts ``/apf_local``, ``sim_robot`` hosts ``/simulation`` (names relative to
the node's namespace).

Example::

    t = config_type("apf_local")
    t.type["max_speed"], t.min["max_speed"], t.defaults["max_speed"]   # 'double', 0.0, 0.22
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

from planner.config.params import NODES, Params, changed_sections, iter_params
from planner.ros1.params import NODE_KEYS, ParamUpdate, apply_overrides

_INT_MIN, _INT_MAX = -(2**31), 2**31 - 1
_TYPES = {bool: "bool", int: "int", float: "double", str: "str"}


def _bounds(kind: str, lo: float | None, hi: float | None) -> tuple[Any, Any]:
    if kind == "double":
        return (
            -math.inf if lo is None else float(lo),
            math.inf if hi is None else float(hi),
        )
    if kind == "int":
        return (_INT_MIN if lo is None else int(lo), _INT_MAX if hi is None else int(hi))
    if kind == "bool":
        return False, True
    return "", ""


def _typed(kind: str, value: Any) -> Any:
    """A tree value as dynamic_reconfigure carries it (its Config message is typed)."""
    if kind == "double":
        return float(value)
    if kind == "int":
        return int(value)
    if kind == "bool":
        return bool(value)
    return str(value)


def _edit_method(kind: str, choices: tuple[Any, ...] | None, doc: str) -> str:
    if not choices:
        return ""
    consts = [
        {
            "name": str(c),
            "type": kind,
            "value": _typed(kind, c),
            "description": str(c),
            "srcline": 0,
            "srcfile": "planner/config/sections.py",
            "cconsttype": "const char * const" if kind == "str" else f"const {kind}",
            "ctype": "std::string" if kind == "str" else kind,
        }
        for c in choices
    ]
    return repr({"enum": consts, "enum_description": doc})


def _group(name: str, gid: int, parameters: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "name": name,
        "type": "",
        "state": True,
        "cstate": "true",
        "id": gid,
        "parent": 0,
        "parameters": parameters,
        "groups": [],
        "srcline": 0,
        "srcfile": "planner/config/sections.py",
        "class": f"DEFAULT::{name.upper()}",
        "parentclass": "DEFAULT",
        "parentname": "Default",
        "field": f"DEFAULT::{name}",
        "upper": name.upper(),
        "lower": name,
    }


def config_type(node: str, params: Params | None = None) -> SimpleNamespace:
    """The dynamic_reconfigure description of tree node ``node`` (defaults from ``params``,
    else the tree's). Attributes as a generated ``*Config`` module has them:
    ``config_description``, ``defaults``, ``min``, ``max``, ``level``, ``type``,
    ``all_level``."""
    if node not in NODES:
        raise ValueError(f"unknown parameter node {node!r}; nodes: {', '.join(NODES)}")
    base = params or Params()
    sections: dict[str, list[dict[str, Any]]] = {}
    defaults: dict[str, Any] = {}
    lo: dict[str, Any] = {}
    hi: dict[str, Any] = {}
    level: dict[str, int] = {}
    types: dict[str, str] = {}
    order: list[str] = []
    for info in iter_params():
        if info.node != node:
            continue
        if info.section not in sections:
            sections[info.section] = []
            order.append(info.section)
        kind = _TYPES[type(info.spec.default)]
        value = _typed(kind, getattr(getattr(base, info.section), info.name))
        mn, mx = _bounds(kind, info.spec.min, info.spec.max)
        bit = 1 << order.index(info.section)
        doc = info.spec.doc + (f" [{info.spec.unit}]" if info.spec.unit else "")
        sections[info.section].append(
            {
                "name": info.name,
                "type": kind,
                "default": value,
                "level": bit,
                "description": doc,
                "min": mn,
                "max": mx,
                "srcline": 0,
                "srcfile": "planner/config/sections.py",
                "edit_method": _edit_method(kind, info.spec.choices, doc),
            }
        )
        defaults[info.name], lo[info.name], hi[info.name] = value, mn, mx
        level[info.name], types[info.name] = bit, kind
    top = _group("Default", 0, [])
    top["groups"] = [_group(s, k + 1, sections[s]) for k, s in enumerate(order)]
    for k in ("class", "parentclass", "parentname", "field", "upper", "lower"):
        top.pop(k)
    return SimpleNamespace(
        name=node,
        config_description=top,
        defaults=defaults,
        min=lo,
        max=hi,
        level=level,
        type=types,
        all_level=(1 << len(order)) - 1,
    )


def node_values(params: Params, node: str) -> dict[str, Any]:
    """``{key: value}`` of tree node ``node`` in ``params``, typed for dynamic_reconfigure."""
    out: dict[str, Any] = {}
    for info in iter_params():
        if info.node == node:
            kind = _TYPES[type(info.spec.default)]
            out[info.name] = _typed(kind, getattr(getattr(params, info.section), info.name))
    return out


def apply_node_values(params: Params, node: str, values: Mapping[str, Any]) -> ParamUpdate:
    """Apply ``{key: value}`` of tree node ``node`` over ``params`` (only what differs);
    values the tree refuses are left out and described in ``rejected``."""
    keys = NODE_KEYS[node]
    current = node_values(params, node)
    fresh = {
        keys[k]: v for k, v in values.items() if k in keys and (k not in current or current[k] != v)
    }
    if not fresh:
        return ParamUpdate(params)
    new, rejected = apply_overrides(params, fresh)
    applied = {k: v for k, v in fresh.items() if not any(r.startswith(k + " ") for r in rejected)}
    return ParamUpdate(new, changed_sections(params, new), applied, rejected)


@dataclass
class Reconfigure:
    """The dynamic_reconfigure servers a node hosts and the ones it follows.

    Args:
        rospy: the rospy module (the node is initialised).
        params: the parameters read at start.
        hosted: ``{tree node: namespace}`` served here (``"~"`` or a resolved name).
        apply: called with each :class:`ParamUpdate` that changed something.
    """

    rospy: Any
    params: Params
    hosted: dict[str, str]
    apply: Callable[[ParamUpdate], None]
    servers: dict[str, Any] = field(default_factory=dict)
    lock: threading.RLock = field(default_factory=threading.RLock)

    def start(self) -> Reconfigure:
        from dynamic_reconfigure.msg import Config as ConfigMsg
        from dynamic_reconfigure.server import Server

        class TreeServer(Server):
            def _clamp(self, config: Any) -> None:
                """No clamping: the parameter tree refuses out-of-range values itself."""

        for node, ns in self.hosted.items():
            t = config_type(node, self.params)
            # Server's namespace "" is the private one ("~set_parameters"); "~" would give
            # "~/set_parameters"
            self.servers[node] = TreeServer(
                t, self._callback(node), namespace="" if ns == "~" else ns
            )
        for node in NODES:
            if node not in self.hosted:
                self.rospy.Subscriber(
                    f"{node}/parameter_updates", ConfigMsg, self._on_update, callback_args=node
                )
        return self

    def _handle(self, node: str, values: Mapping[str, Any], *, announce: bool) -> ParamUpdate:
        with self.lock:
            upd = apply_node_values(self.params, node, values)
            for r in upd.rejected:
                self.rospy.logwarn("parameter %s (keeping the previous value)", r)
            if upd.changed:
                self.params = upd.params
                if announce:
                    shown = ", ".join(
                        f"{k.rsplit('.', 1)[-1]}={v!r}" for k, v in upd.applied.items()
                    )
                    self.rospy.loginfo("parameters changed: %s", shown)
                self.apply(upd)
            return upd

    def _callback(self, node: str) -> Callable[[Any, int], Any]:
        def cb(config: Any, level: int) -> Any:
            try:
                values = {k: config[k] for k in NODE_KEYS[node] if k in config}
                self._handle(node, values, announce=level != ~0)
            except Exception as exc:  # noqa: BLE001 - a failed apply must not kill the server
                self.rospy.logerr("parameter update of %s failed: %s", node, exc)
            with self.lock:
                for k, v in node_values(self.params, node).items():
                    config[k] = v
            return config

        return cb

    def _on_update(self, msg: Any, node: str) -> None:
        values = {p.name: p.value for p in (*msg.bools, *msg.ints, *msg.strs, *msg.doubles)}
        try:
            self._handle(node, values, announce=True)
        except Exception as exc:  # noqa: BLE001
            self.rospy.logerr("parameter update from %s failed: %s", node, exc)


def start_reconfigure(node: Any, apply: Callable[[ParamUpdate], None]) -> Reconfigure:
    """Serve a :class:`~planner.ros1.params.ParamNode`'s dynamic_reconfigure servers (its
    ``hosted`` mapping) and follow the others; ``apply`` gets each update that changed
    something (refused values are logged)."""
    rospy = node._rospy
    hosted = {n: ns if ns == "~" else rospy.resolve_name(ns) for n, ns in node.hosted.items()}
    return Reconfigure(rospy, node._watch.params, hosted, apply).start()
