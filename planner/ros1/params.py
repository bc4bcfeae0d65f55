"""The parameter server side of the nodes: every exported key in, validated; live changes
through dynamic_reconfigure.

Each node reads the whole parameter tree from the exported ROS 1 layout loaded at the launch
root: its own node's keys from its private namespace (``~att_gain``), the others by relative
name (``inflation_layer/inflation_radius``). :class:`ParamWatcher` applies only what changed
(a rejected value is reported once and the previous value stays). After start-up, changes
come through the dynamic_reconfigure servers generated from the tree
(:mod:`planner.ros1.reconfigure`): :class:`ParamNode` hosts its servers and follows the others.

Example::

    watch = ParamWatcher(Params())
    upd = watch.update({"apf_local": {"att_gain": 2.0}})
    upd.params.local_planner.att_gain   # 2.0; upd.changed == {"local_planner"}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from planner.config.params import (
    NODE_GLOBAL,
    NODES,
    Params,
    changed_sections,
    iter_params,
    with_values,
)
from planner.errors import ParameterError


def _node_keys() -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {n: {} for n in NODES}
    for info in iter_params():
        out[info.node][info.name] = info.path
    return out


NODE_KEYS: dict[str, dict[str, str]] = _node_keys()


def overrides_from_namespaces(namespaces: Mapping[str, Any]) -> dict[str, Any]:
    """``{node: {key: value}}`` as read from the parameter server -> ``{section.name: value}``.

    Keys that are not in the parameter tree (a node's extra settings) and bodies that are
    not mappings are ignored."""
    out: dict[str, Any] = {}
    for node, keys in NODE_KEYS.items():
        body = namespaces.get(node)
        if not isinstance(body, Mapping):
            continue
        for key, value in body.items():
            path = keys.get(str(key))
            if path is not None:
                out[path] = value
    return out


def apply_overrides(base: Params, values: Mapping[str, Any]) -> tuple[Params, list[str]]:
    """Apply ``{section.name: value}`` over ``base``; values that fail validation (alone or
    against the rest of the tree) are skipped and described in the returned list."""
    if not values:
        return base, []
    try:
        return with_values(base, values), []
    except ParameterError:
        pass
    out = base
    rejected: list[str] = []
    for path, value in values.items():
        try:
            out = with_values(out, {path: value})
        except ParameterError as exc:
            rejected.append(f"{path} = {value!r} rejected: {exc}")
    return out, rejected


@dataclass
class ParamUpdate:
    """What one poll of the parameter server changed."""

    params: Params
    changed: set[str] = field(default_factory=set)
    applied: dict[str, Any] = field(default_factory=dict)
    rejected: list[str] = field(default_factory=list)


class ParamWatcher:
    """Tracks the values last read from the parameter server and applies only the ones that
    changed since, so a rejected value is reported once rather than on every poll."""

    def __init__(self, base: Params) -> None:
        self.params = base
        self._seen: dict[str, Any] = {}

    def update(self, namespaces: Mapping[str, Any]) -> ParamUpdate:
        overrides = overrides_from_namespaces(namespaces)
        fresh = {k: v for k, v in overrides.items() if k not in self._seen or self._seen[k] != v}
        self._seen.update(fresh)
        if not fresh:
            return ParamUpdate(self.params)
        new, rejected = apply_overrides(self.params, fresh)
        changed = changed_sections(self.params, new)
        applied = {
            k: v for k, v in fresh.items() if not any(r.startswith(k + " ") for r in rejected)
        }
        self.params = new
        return ParamUpdate(new, changed, applied, rejected)


def read_namespaces(rospy: Any, own: str) -> dict[str, Any]:
    """The four parameter sections from the server: ``own`` from ``~``, the others by relative
    name (resolved in the node's namespace)."""
    out: dict[str, Any] = {}
    for node in NODES:
        name = "~" if node == own else node
        try:
            value = rospy.get_param(name, {})
        except Exception:  # noqa: BLE001 - a lost master must not kill the poll
            value = {}
        out[node] = value if isinstance(value, Mapping) else {}
    return out


class ParamNode:
    """Parameter reading and dynamic_reconfigure shared by the nodes."""

    own: str = NODE_GLOBAL
    #: tree nodes whose dynamic_reconfigure server this node hosts -> namespace (``"~"``: the
    #: node's private namespace; otherwise a name relative to the node's namespace)
    hosted: Mapping[str, str] = {NODE_GLOBAL: "~"}

    def _init_params(self, rospy: Any, base: Params) -> Params:
        self._rospy = rospy
        self._watch = ParamWatcher(base)
        upd = self._watch.update(read_namespaces(rospy, self.own))
        for r in upd.rejected:
            rospy.logwarn("parameter %s", r)
        return upd.params
