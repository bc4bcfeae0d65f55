"""Laser sensor presets: a name -> the canonical parameter values of a real scanner.

A preset sets the sensor's own properties (field of view, beam count, range limits, noise) in
the ``simulation`` node; where the sensor is mounted (``simulation.laser_offset_*``) belongs
to the robot (:mod:`planner.config.robot_presets`), and beam dropout to the environment, so
presets leave them alone. Selected with a scenario's ``sensor:`` key or the CLI's
``--sensor NAME``; values given explicitly (``simulation:`` block, ``--set``) win over the
preset's.

- ``lds_01``: ROBOTIS LDS-01 (TurtleBot3 Burger/Waffle): 360 deg, 1 deg resolution
  (360 beams), 0.12-3.5 m (ROBOTIS e-Manual, "LDS-01 specifications"); accuracy +-15 mm
  below 0.5 m, hence 0.01 m noise. These are the tree's defaults.
- ``ust_10``: Hokuyo UST-10LX (Clearpath Jackal, the BARN Challenge's scanner): 270 deg,
  0.25 deg resolution (1081 beams, both ends included), 0.06 m minimum; 30 m maximum as the
  Jackal's simulated UST-10 reports (the datasheet guarantees 10 m on white targets),
  accuracy +-40 mm, hence 0.02 m noise.

Example::

    from planner.config.params import Params
    p = apply_sensor_preset(Params(), "ust_10")
    (p.laser.num_beams, p.laser.range_max)   # (1081, 30.0)
    sensor_preset("lds_01").values["simulation.num_beams"]   # 360
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from planner.config.names import did_you_mean
from planner.config.values import with_values
from planner.errors import ParameterError
from planner.fileio import short_repr


@dataclass(frozen=True)
class SensorPreset:
    """A named scanner: ``values`` maps canonical parameter names to their values."""

    name: str
    description: str
    values: Mapping[str, Any]


def _preset(name: str, description: str, **values: Any) -> SensorPreset:
    return SensorPreset(
        name, description, MappingProxyType({f"simulation.{k}": v for k, v in values.items()})
    )


#: Every preset by name.
SENSOR_PRESETS: Mapping[str, SensorPreset] = MappingProxyType(
    {
        p.name: p
        for p in (
            _preset(
                "lds_01",
                "ROBOTIS LDS-01 (TurtleBot3): 360 deg, 360 beams, 0.12-3.5 m",
                angle_min=-math.pi,
                angle_max=math.pi,
                num_beams=360,
                range_min=0.12,
                range_max=3.5,
                noise_std=0.01,
            ),
            _preset(
                "ust_10",
                "Hokuyo UST-10LX (Jackal): 270 deg, 1081 beams, 0.06-30 m",
                angle_min=-0.75 * math.pi,
                angle_max=0.75 * math.pi,
                num_beams=1081,
                range_min=0.06,
                range_max=30.0,
                noise_std=0.02,
            ),
        )
    }
)


def sensor_preset(name: str) -> SensorPreset:
    """The preset called ``name``; an unknown name raises :class:`ParameterError` naming the
    known ones."""
    if not isinstance(name, str) or name not in SENSOR_PRESETS:
        known = ", ".join(SENSOR_PRESETS)
        hint = did_you_mean(name, list(SENSOR_PRESETS)) if isinstance(name, str) else ""
        raise ParameterError(f"unknown sensor preset {short_repr(name)}{hint} (known: {known})")
    return SENSOR_PRESETS[name]


def apply_sensor_preset(params: Any, name: str) -> Any:
    """``params`` (a :class:`~planner.config.params.Params`) with the preset's values."""
    return with_values(params, dict(sensor_preset(name).values))


__all__ = ["SENSOR_PRESETS", "SensorPreset", "apply_sensor_preset", "sensor_preset"]
