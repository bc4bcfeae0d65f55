"""Robot presets: a name -> the canonical parameter values of a real robot, and its laser.

A preset sets what belongs to the robot: its footprint (``footprint`` or ``robot_radius``,
``footprint_padding``), its velocity and acceleration limits, the speed its navigation
stack drives at (``apf_local.max_speed``), where its laser sits (``simulation.laser_offset_*``)
and which laser it carries: a sensor preset of :mod:`planner.config.sensor_presets`, applied
with it. Selected with a scenario's ``robot:`` key, the CLI's ``--robot NAME`` or the studio's
robot menu. Order: the robot preset, then its sensor preset, then a scenario's ``sensor:``,
then explicit values (``params:``/``simulation:`` blocks, ``--set``), so the later wins.

- ``burger``: ROBOTIS TurtleBot3 Burger, the tree's defaults: the 0.105 m disc of
  turtlebot3_navigation's ``costmap_common_params_burger.yaml`` (``robot_radius: 0.105``; the
  same file's polygon ``[[-0.105, -0.105], [-0.105, 0.105], [0.041, 0.105], [0.041, -0.105]]``
  can be set as ``footprint``), the Burger's published 0.22 m/s and 2.84 rad/s maxima (the
  tree allows 0.26 m/s of hardware headroom), the LDS-01 (``lds_01``) at the centre.
- ``jackal``: Clearpath Jackal, with the values Clearpath ships in its ROS packages
  (github.com/jackal/jackal):

  * footprint ``[[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]`` (0.42 m x
    0.33 m) and ``footprint_padding: 0.1``: ``jackal_navigation/params/costmap_common_params.yaml``;
  * hardware limits 2.0 m/s (reverse the same: "whenever a min_* is unspecified, default to
    -max_*"), 20 m/s^2, 4.0 rad/s, 25 rad/s^2: ``jackal_control/config/control.yaml``
    (``jackal_velocity_controller``);
  * driven at 0.5 m/s, the ``max_vel_x`` of its move_base local planner:
    ``jackal_navigation/params/base_local_planner_params.yaml``;
  * a Hokuyo UST-10 (``ust_10``) on the front mount, 0.12 m ahead of ``base_link``
    (``mount_spacing``, ``front_mount_joint`` in ``jackal_description/urdf/jackal.urdf.xacro``;
    the BARN Challenge's Jackal carries this scanner).

Example::

    from planner.config.params import Params
    p = apply_robot_preset(Params(), "jackal")
    (p.robot.footprint_padding, p.laser.num_beams, p.local_planner.max_speed)  # (0.1, 1081, 0.5)
    apply_robot_preset(Params(), "burger") == Params()                         # True
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from planner.config.names import did_you_mean
from planner.config.sensor_presets import sensor_preset
from planner.config.values import with_values
from planner.errors import ParameterError
from planner.fileio import short_repr


@dataclass(frozen=True)
class RobotPreset:
    """A named robot: ``values`` maps canonical parameter names to values; ``sensor`` names
    its laser (a sensor preset)."""

    name: str
    description: str
    sensor: str
    values: Mapping[str, Any]


#: The default robot (the tree's defaults).
DEFAULT_ROBOT = "burger"

#: Every preset by name.
ROBOT_PRESETS: Mapping[str, RobotPreset] = MappingProxyType(
    {
        p.name: p
        for p in (
            RobotPreset(
                "burger",
                "TurtleBot3 Burger: 0.105 m disc, 0.26 m/s, LDS-01 (the defaults)",
                "lds_01",
                MappingProxyType(
                    {
                        "apf_local.footprint": "[]",
                        "apf_local.robot_radius": 0.105,
                        "apf_local.footprint_padding": 0.0,
                        "apf_local.max_vel_x": 0.26,
                        "apf_local.min_vel_x": -0.1,
                        "apf_local.max_vel_theta": 2.84,
                        "apf_local.acc_lim_x": 2.5,
                        "apf_local.decel_lim_x": 2.5,
                        "apf_local.acc_lim_theta": 3.2,
                        "apf_local.max_speed": 0.25,
                        "simulation.laser_offset_x": 0.0,
                        "simulation.laser_offset_y": 0.0,
                        "simulation.laser_offset_yaw": 0.0,
                    }
                ),
            ),
            RobotPreset(
                "jackal",
                "Clearpath Jackal: 0.42 x 0.33 m box (+0.1 m padding), 0.5 m/s, UST-10",
                "ust_10",
                MappingProxyType(
                    {
                        "apf_local.footprint": [
                            [-0.21, -0.165],
                            [-0.21, 0.165],
                            [0.21, 0.165],
                            [0.21, -0.165],
                        ],
                        "apf_local.footprint_padding": 0.1,
                        "apf_local.max_vel_x": 2.0,
                        "apf_local.min_vel_x": -2.0,
                        "apf_local.max_vel_theta": 4.0,
                        "apf_local.acc_lim_x": 20.0,
                        "apf_local.decel_lim_x": 20.0,
                        "apf_local.acc_lim_theta": 25.0,
                        "apf_local.max_speed": 0.5,
                        "simulation.laser_offset_x": 0.12,
                        "simulation.laser_offset_y": 0.0,
                        "simulation.laser_offset_yaw": 0.0,
                    }
                ),
            ),
        )
    }
)


def robot_preset(name: str) -> RobotPreset:
    """The preset called ``name``; an unknown name raises :class:`ParameterError` naming the
    known ones."""
    if not isinstance(name, str) or name.strip() not in ROBOT_PRESETS:
        known = ", ".join(ROBOT_PRESETS)
        hint = did_you_mean(name.strip(), list(ROBOT_PRESETS)) if isinstance(name, str) else ""
        raise ParameterError(f"unknown robot preset {short_repr(name)}{hint} (known: {known})")
    return ROBOT_PRESETS[name.strip()]


def robot_preset_values(name: str) -> dict[str, Any]:
    """Every value the preset sets: its sensor preset's, then its own."""
    p = robot_preset(name)
    return {**sensor_preset(p.sensor).values, **p.values}


def apply_robot_preset(params: Any, name: str) -> Any:
    """``params`` (a :class:`~planner.config.params.Params`) with the preset's values (its
    sensor's too), validated."""
    return with_values(params, robot_preset_values(name))


def matching_robot_preset(params: Any) -> str | None:
    """The name of the preset whose values ``params`` hold (None: none matches)."""
    for name in ROBOT_PRESETS:
        try:
            if apply_robot_preset(params, name) == params:
                return name
        except ParameterError:
            continue
    return None


__all__ = [
    "DEFAULT_ROBOT",
    "ROBOT_PRESETS",
    "RobotPreset",
    "apply_robot_preset",
    "matching_robot_preset",
    "robot_preset",
    "robot_preset_values",
]
