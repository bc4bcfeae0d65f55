"""From the parameter tree to the objects the navigation core plans and drives with.

One mapping each, used by the simulator, the ROS nodes and the CLI alike: the robot's
footprint, the planning costmap (fix 3: costmap_2d inflation, or lethal walls only; its
inscribed zone is the padded footprint's inscribed radius plus ``safety_margin``), the A*
options and the robot's kinematic limits.

Example::

    from planner.planning.astar import GlobalPlanner

    costmap = build_costmap(grid, params)
    planner = GlobalPlanner(costmap, planner_options(params))
"""

from __future__ import annotations

from planner.config.params import Params
from planner.control.kinematics import RobotLimits
from planner.planning.astar import PlannerOptions
from planner.world.costmap import Costmap, inflate
from planner.world.footprint import Footprint
from planner.world.grid import OccupancyGrid
from planner.world.layered_costmap import LayeredCostmap
from planner.world.obstacle_layer import ObstacleLayerOptions


def robot_footprint(params: Params) -> Footprint:
    """The robot's footprint: the ``footprint`` polygon, or the ``robot_radius`` disc when it
    is ``[]``; padded by ``footprint_padding`` (for planning)."""
    return Footprint.from_params(params.robot)


def planner_options(params: Params) -> PlannerOptions:
    """The A* options of ``params`` (astar_global)."""
    gp = params.global_planner
    return PlannerOptions(
        connectivity=gp.connectivity,
        weight=gp.weight,
        heuristic=gp.heuristic,  # type: ignore[arg-type]
        allow_corner_cutting=gp.allow_corner_cutting,
        cost_travel_multiplier=gp.cost_travel_multiplier,
        lethal_cost_threshold=gp.lethal_cost_threshold,
        allow_unknown=gp.allow_unknown,
        goal_tolerance=gp.tolerance,
        start_tolerance=gp.start_tolerance,
        simplify=gp.simplify,
        timeout=gp.max_planning_time,
    )


def build_costmap(grid: OccupancyGrid, params: Params) -> Costmap:
    """The planning costmap for ``params`` (fix 3 off: lethal walls only, no inflation)."""
    cp = params.costmap
    fp = robot_footprint(params)
    return inflate(
        grid,
        inscribed_radius=fp.inscribed_radius + cp.safety_margin if cp.enabled else 0.0,
        circumscribed_radius=fp.circumscribed_radius + cp.safety_margin if cp.enabled else 0.0,
        inflation_radius=cp.inflation_radius if cp.enabled else 0.0,
        cost_scaling_factor=cp.cost_scaling_factor,
        lethal_threshold=cp.lethal_threshold,
        unknown_mode=cp.unknown_mode,  # type: ignore[arg-type]
    )


def obstacle_layer_options(params: Params) -> ObstacleLayerOptions:
    """The obstacle layer's options of ``params`` (obstacle_layer; footprint clearing
    empties the padded footprint: the polygon, or a disc's 16-gon as costmap_2d)."""
    ol = params.obstacle_layer
    fp = robot_footprint(params)
    poly = tuple((float(x), float(y)) for x, y in fp.padded_polygon) if fp.is_polygon else ()
    return ObstacleLayerOptions(
        combination_method=ol.combination_method,
        footprint_clearing_enabled=ol.footprint_clearing_enabled,
        marking=ol.marking,
        clearing=ol.clearing,
        obstacle_max_range=ol.obstacle_max_range,
        obstacle_min_range=ol.obstacle_min_range,
        raytrace_max_range=ol.raytrace_max_range,
        raytrace_min_range=ol.raytrace_min_range,
        inf_is_valid=ol.inf_is_valid,
        track_unknown_space=ol.track_unknown_space,
        rolling_window=ol.rolling_window,
        width=ol.width,
        height=ol.height,
        footprint_radius=fp.inscribed_radius,
        footprint=poly,
        update_frequency=ol.update_frequency,
    )


def build_layered_costmap(grid: OccupancyGrid, params: Params) -> LayeredCostmap:
    """The static + obstacle layer costmap for ``params`` (inflation as
    :func:`build_costmap`)."""
    cp = params.costmap
    fp = robot_footprint(params)
    return LayeredCostmap(
        grid,
        inscribed_radius=fp.inscribed_radius + cp.safety_margin if cp.enabled else 0.0,
        circumscribed_radius=fp.circumscribed_radius + cp.safety_margin if cp.enabled else 0.0,
        inflation_radius=cp.inflation_radius if cp.enabled else 0.0,
        cost_scaling_factor=cp.cost_scaling_factor,
        lethal_threshold=cp.lethal_threshold,
        unknown_mode=cp.unknown_mode,  # type: ignore[arg-type]
        layer=obstacle_layer_options(params),
    )


def robot_limits(params: Params) -> RobotLimits:
    """The robot's circumscribed footprint radius (unpadded body) and velocity/acceleration
    limits."""
    r = params.robot
    return RobotLimits(
        radius=robot_footprint(params).body_circumscribed_radius,
        max_vel_x=r.max_vel_x,
        min_vel_x=r.min_vel_x,
        max_vel_theta=r.max_vel_theta,
        acc_lim_x=r.acc_lim_x,
        decel_lim_x=r.decel_lim_x,
        acc_lim_theta=r.acc_lim_theta,
    )
