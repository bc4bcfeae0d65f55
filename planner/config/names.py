"""Parameter names: one canonical name per parameter, the old ones as aliases, one resolver.

The canonical name is the exported YAML path ``node.key`` (``apf_local.att_gain``,
``inflation_layer.inflation_radius``, ``simulation.seed``): it is what ``--set``, sweeps,
scenarios, the studio, the ROS bridge and every error message use. :func:`resolve` (behind
:func:`param_info`, hence behind ``with_values``, ``get_value``, ``--set``, sweeps and the
ROS bridge) accepts, in this order:

1. the canonical ``node.key``;
2. an alias: the Python attribute path ``section.key`` (``local_planner.att_gain``,
   ``costmap.inflation_radius``, ``laser.num_beams``), the old node name ``sim_robot.key``, or
   an old key (:data:`RENAMED_KEYS`: ``max_v`` -> ``apf_local.max_vel_x``, ...) under its node
   or section (``robot.max_v``, ``apf_local.max_v``), or a key under the node it moved from
   (:data:`MOVED_KEYS`: ``apf_local.mark_traps`` -> ``astar_global.mark_traps``);
3. a bare key (``att_gain``, or an old one such as ``max_v``) when exactly one parameter has
   it; several give an "ambiguous" error naming them;

and refuses anything else with a "did you mean" naming canonical names. ``dt`` (the old
control period, s, under ``simulation``) is not a plain rename: it resolves to
``apf_local.controller_frequency`` with a value conversion (``1 / dt``, :attr:`Resolved.convert`)
that every importer applies.

Example::

    resolve_name("att_gain").path            # 'apf_local.att_gain'
    resolve_name("robot.max_v").path         # 'apf_local.max_vel_x'
    resolve("dt").convert(0.05)              # 20.0 (Hz)
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from planner.config.spec import NODE_SIM, NODES
from planner.config.tree import INFOS, ParamInfo
from planner.errors import ParameterError
from planner.fileio import short_repr

#: A name longer than this is unknown without a "did you mean" (no fuzzy match on megabytes).
_MAX_NAME = 200

#: Old node names accepted on import (``sim_robot:`` blocks, ``sim_robot.seed``).
NODE_ALIASES: dict[str, str] = {"sim_robot": NODE_SIM}

#: Old keys renamed to their ROS/Nav2 names: old key -> canonical name.
RENAMED_KEYS: dict[str, str] = {
    "max_v": "apf_local.max_vel_x",
    "min_v": "apf_local.min_vel_x",
    "max_w": "apf_local.max_vel_theta",
    "max_accel_v": "apf_local.acc_lim_x",
    "max_decel_v": "apf_local.decel_lim_x",
    "max_accel_w": "apf_local.acc_lim_theta",
    "lethal_cost": "astar_global.lethal_cost_threshold",
    "goal_tolerance": "astar_global.tolerance",
}

#: Keys that moved to another node: old ``node.key`` -> canonical name (the planner marks
#: the traps, so their switch and size are the global planner's).
MOVED_KEYS: dict[str, str] = {
    "apf_local.mark_traps": "astar_global.mark_traps",
    "apf_local.trap_radius": "astar_global.trap_radius",
    # Nav2's spelling (a bare ``enabled`` would clash with inflation_layer.enabled)
    "obstacle_layer.enabled": "obstacle_layer.use_obstacle_layer",
}

#: The old control period: ``dt`` seconds -> ``controller_frequency`` = 1/dt Hz.
PERIOD_KEY = "dt"
FREQUENCY_NAME = "apf_local.controller_frequency"
#: Where ``dt`` was accepted: ``simulation.dt`` (its old place) and under the new node.
_PERIOD_PLACES = ("simulation", "sim_robot", "local_planner", "apf_local")


def period_to_frequency(value: Any) -> float:
    """The old ``dt`` (control period, s) as ``controller_frequency`` (Hz): ``1 / dt``."""
    where = f"dt (the old control period; now {FREQUENCY_NAME} = 1/dt)"
    if isinstance(value, bool):
        raise ParameterError(f"{where} must be a number of seconds, got {short_repr(value)}")
    try:
        dt = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{where} must be a number of seconds, got {short_repr(value)}"
        ) from None
    if not (math.isfinite(dt) and dt > 0.0):
        raise ParameterError(
            f"{where} must be a positive number of seconds, got {short_repr(value)}"
        )
    return 1.0 / dt


@dataclass(frozen=True)
class Resolved:
    """A parameter name as given, and what it names."""

    info: ParamInfo
    given: str
    #: Converts a value given under this name to the parameter's unit (only for ``dt``).
    convert: Callable[[Any], Any] | None = None

    @property
    def is_alias(self) -> bool:
        return self.given != self.info.path


def did_you_mean(key: str, candidates: Sequence[str], *, n: int = 3) -> str:
    """`` (did you mean 'a', 'b'?)`` for the up to ``n`` candidates closest to ``key`` (for
    dotted names, by the last part when the whole name matches none), else ``""``."""
    candidates = list(candidates)
    close = difflib.get_close_matches(key, candidates, n=n, cutoff=0.6)
    if not close:
        short = [c.rsplit(".", 1)[-1] for c in candidates]
        tail = key.rsplit(".", 1)[-1]
        close = [candidates[short.index(m)] for m in difflib.get_close_matches(tail, short, n=n)]
    return _suggestion(close)


def _closest(word: str, candidates: Sequence[str], *, n: int = 3) -> list[str]:
    """The up to ``n`` candidates closest to ``word`` (ratio >= 0.6 and within 0.1 of the
    best one, so a clear match is not followed by weak ones)."""
    scored = []
    for c in candidates:
        sm = difflib.SequenceMatcher(None, word, c)
        if sm.real_quick_ratio() >= 0.6 and sm.quick_ratio() >= 0.6 and sm.ratio() >= 0.6:
            scored.append((sm.ratio(), c))
    scored.sort(key=lambda t: -t[0])
    if not scored:
        return []
    best = scored[0][0]
    return [c for r, c in scored[:n] if r >= best - 0.1]


def _suggestion(names: Iterable[str]) -> str:
    names = list(dict.fromkeys(names))
    return f" (did you mean {', '.join(repr(c) for c in names)}?)" if names else ""


class NameTable:
    """Every accepted name of a set of parameters, and the resolver over them.

    ``infos`` are the parameters (the whole tree by default); ``renamed`` maps old keys to
    canonical names. The module-level functions use the table of the whole tree.
    """

    def __init__(
        self,
        infos: Iterable[ParamInfo] = INFOS,
        *,
        renamed: Mapping[str, str] = RENAMED_KEYS,
        node_aliases: Mapping[str, str] = NODE_ALIASES,
        moved: Mapping[str, str] = MOVED_KEYS,
    ) -> None:
        self.infos = tuple(infos)
        self.canonical: dict[str, ParamInfo] = {i.path: i for i in self.infos}
        self.node_aliases = dict(node_aliases)
        self.renamed = dict(renamed)
        self.nodes = tuple(dict.fromkeys(i.node for i in self.infos))
        #: alias form (dotted) -> what it names
        self.aliases: dict[str, Resolved] = {}
        #: bare key -> the parameters it names (current and old keys)
        self.bare: dict[str, list[Resolved]] = {}

        def add(form: str, r: Resolved) -> None:
            if form in self.canonical:
                return
            known = self.aliases.get(form)
            if known is not None and known.info != r.info:
                raise AssertionError(f"alias {form} names {known.info.path} and {r.info.path}")
            self.aliases[form] = r

        def places(info: ParamInfo) -> list[str]:
            olds = [a for a, node in self.node_aliases.items() if node == info.node]
            return list(dict.fromkeys([info.node, info.section, *olds]))

        for info in self.infos:
            for place in places(info):
                add(f"{place}.{info.name}", Resolved(info, f"{place}.{info.name}"))
            self.bare.setdefault(info.name, []).append(Resolved(info, info.name))
        for old, target in renamed.items():
            new = self.canonical.get(target)
            if new is None:
                continue
            for place in places(new):
                add(f"{place}.{old}", Resolved(new, f"{place}.{old}"))
            self.bare.setdefault(old, []).append(Resolved(new, old))
        #: old ``node.key`` forms of moved keys (accepted inside their old node's block too)
        self.moved = {form for form, target in moved.items() if target in self.canonical}
        for form in self.moved:
            add(form, Resolved(self.canonical[moved[form]], form))
        freq = self.canonical.get(FREQUENCY_NAME)
        if freq is not None:
            for place in _PERIOD_PLACES:
                form = f"{place}.{PERIOD_KEY}"
                add(form, Resolved(freq, form, period_to_frequency))
            self.bare.setdefault(PERIOD_KEY, []).append(
                Resolved(freq, PERIOD_KEY, period_to_frequency)
            )

    # ---------------------------------------------------------------- lookups

    def resolve(self, name: str, *, bare: bool = True) -> Resolved:
        """What ``name`` names (see the module doc for the rules).

        Raises:
            ParameterError: unknown or ambiguous, with a "did you mean" of canonical names.
        """
        given = str(name).strip()
        if len(given) > _MAX_NAME:
            raise ParameterError(f"unknown parameter {short_repr(given)}")
        info = self.canonical.get(given)
        if info is not None:
            return Resolved(info, given)
        alias = self.aliases.get(given)
        if alias is not None:
            return Resolved(alias.info, given, alias.convert)
        if bare and "." not in given:
            hits = self.bare.get(given, [])
            if len({h.info.path for h in hits}) == 1:
                return Resolved(hits[0].info, given, hits[0].convert)
            if hits:
                raise ParameterError(
                    f"ambiguous parameter name {given!r}: {len(hits)} parameters have this key"
                    + _suggestion(h.info.path for h in hits)
                )
        raise ParameterError(f"unknown parameter {given!r}{self.suggest(given)}")

    def resolve_in_node(self, node: str, key: str) -> Resolved:
        """A YAML key inside a node block (``apf_local: {max_v: ...}``): the node's own keys,
        its old keys and ``dt``; no bare lookup across nodes.

        Raises:
            ParameterError: ``unknown parameter node/key`` with a "did you mean" (a close key
            of the node, or the node the key belongs to).
        """
        given = str(node).strip()
        node = self.node_of(given)
        key = str(key).strip()
        if len(key) > _MAX_NAME:
            raise ParameterError(f"unknown parameter {given}/{short_repr(key)}")
        form = f"{node}.{key}"
        info = self.canonical.get(form)
        if info is not None:
            return Resolved(info, form)
        alias = self.aliases.get(form)
        if alias is not None and (
            alias.info.node == node or alias.convert is not None or form in self.moved
        ):
            return Resolved(alias.info, form, alias.convert)
        own = {i.name: i.path for i in self.infos if i.node == node}
        own.update({old: t for old, t in self.renamed.items() if t in own.values()})
        close = [h.info.path for h in self.bare.get(key, [])]  # a key of another node
        if not close:
            close = [own[k] for k in _closest(key, list(own))]
        raise ParameterError(f"unknown parameter {given}/{key}{_suggestion(close)}")

    def node_of(self, node: str) -> str:
        """A node name (or an old one: ``sim_robot``) as the node it is; else raise."""
        n = str(node).strip()
        n = self.node_aliases.get(n, n)
        if n not in self.nodes:
            known = [*self.nodes, *self.node_aliases]
            if len(n) > _MAX_NAME:
                raise ParameterError(f"unknown node {short_repr(node)}")
            raise ParameterError(f"unknown node {short_repr(node)}{did_you_mean(n, known)}")
        return n

    def suggest(self, name: str) -> str:
        """`` (did you mean ...?)`` naming canonical names close to ``name``, or ``""``.

        A key that exists in another node names that parameter; a close key under a known
        node or section names the close keys there; else the closest names of all forms."""
        prefix, _, tail = name.rpartition(".")
        exact = [h.info.path for h in self.bare.get(tail, [])]
        if exact:
            return _suggestion(exact)
        place = self.node_aliases.get(prefix, prefix)
        keys = {
            k: [h.info.path for h in hits if place in (h.info.node, h.info.section)]
            for k, hits in self.bare.items()
        }
        keys = {k: v for k, v in keys.items() if v}
        if prefix and keys:
            close = [p for k in _closest(tail, list(keys)) for p in keys[k]]
        else:
            forms = {p: p for p in self.canonical}
            forms.update({a: r.info.path for a, r in self.aliases.items()})
            close = [forms[f] for f in _closest(name, list(forms))]
            if not close:
                close = [h.info.path for k in _closest(tail, list(self.bare)) for h in self.bare[k]]
        return _suggestion(list(dict.fromkeys(close))[:3])

    def forms(self, path: str) -> list[str]:
        """Every name accepted for the parameter ``path`` (canonical first, bare ones too)."""
        info = self.resolve(path).info
        out = [info.path]
        out += [a for a, r in self.aliases.items() if r.info == info]
        out += [k for k, hits in self.bare.items() if any(h.info == info for h in hits)]
        return out


#: The table of the whole tree.
NAMES = NameTable()


def resolve(name: str, *, bare: bool = True) -> Resolved:
    """What ``name`` names in the whole tree (see the module doc); raises ParameterError."""
    return NAMES.resolve(name, bare=bare)


def resolve_name(name: str) -> ParamInfo:
    """The parameter ``name`` names, in any accepted form; raises ParameterError."""
    return NAMES.resolve(name).info


def param_info(path: str) -> ParamInfo:
    """The parameter a name names (canonical ``node.key``, an alias or a unique bare key);
    unknown or ambiguous names get a "did you mean" error."""
    return NAMES.resolve(path).info


def canonical_name(name: str) -> str:
    """``name`` in its canonical form ``node.key``."""
    return NAMES.resolve(name).info.path


#: Every alias form -> the canonical name it stands for (for docs and tests).
ALIASES: dict[str, str] = {a: r.info.path for a, r in NAMES.aliases.items()}

__all__ = [
    "ALIASES",
    "NAMES",
    "NODES",
    "MOVED_KEYS",
    "NODE_ALIASES",
    "RENAMED_KEYS",
    "NameTable",
    "Resolved",
    "canonical_name",
    "did_you_mean",
    "param_info",
    "period_to_frequency",
    "resolve",
    "resolve_name",
]
