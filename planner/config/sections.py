"""The parameter sections: one frozen dataclass per part of the stack, every field declared
once with :func:`~planner.config.spec.param` (default, bounds, step, unit, doc).

The field name is the YAML key; the section's node (:data:`planner.config.tree.SECTION_NODES`,
or a field's ``node``) is the YAML block it is written in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.config.polygon import NO_FOOTPRINT, parse_footprint
from planner.config.spec import NODE_GLOBAL, NODE_INFLATION, NODE_SIM, param


@dataclass(frozen=True)
class GlobalPlannerParams:
    """A* global planner (the seed's ``astar_global`` node)."""

    connectivity: int = param(8, doc="4 or 8 neighbours per cell", choices=(4, 8))
    weight: float = param(
        1.1,
        doc="heuristic weight; 1.0 is optimal, larger searches faster",
        min=1.0,
        max=5.0,
        step=0.05,
    )
    heuristic: str = param(
        "octile", doc="A* heuristic", choices=("octile", "euclidean", "manhattan")
    )
    allow_corner_cutting: bool = param(False, doc="allow diagonal steps past blocked corners")
    cost_travel_multiplier: float = param(
        2.0,
        doc="Smac 2D cost penalty: step*(1 + m*cost/252); 0 = geometric A*",
        min=0.0,
        max=10.0,
        step=0.1,
    )
    lethal_cost_threshold: int = param(
        253,
        doc="cells with cost >= this are impassable (253 = inscribed)",
        min=1,
        max=255,
        step=1,
    )
    allow_unknown: bool = param(False, doc="plan through unknown (255) cells")
    tolerance: float = param(
        0.25,
        doc="if the goal cell is blocked, use a free cell within this distance",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.05,
    )
    start_tolerance: float = param(
        0.3,
        doc="if the robot stands in the inscribed zone, start from a free cell this near",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.05,
    )
    simplify: bool = param(False, doc="line-of-sight shortcut of the path (never into walls)")
    max_planning_time: float = param(
        2.0,
        doc="give up planning after this long (0 = no limit)",
        unit="s",
        min=0.0,
        max=30.0,
        step=0.1,
    )
    min_replan_interval: float = param(
        1.5,
        doc="replan throttle: at most one replan per interval (fix 5)",
        unit="s",
        min=0.0,
        max=10.0,
        step=0.1,
    )
    replan_on_block: bool = param(
        True, doc="replan when the laser sees the remaining path blocked (fix 5)"
    )
    planner_frequency: float = param(
        0.0,
        doc="fixed-rate replanning (0 = only on events, as move_base)",
        unit="Hz",
        min=0.0,
        max=20.0,
        step=0.5,
    )
    blocked_path_horizon: float = param(
        2.0,
        doc="how far ahead along the path the blocked check looks",
        unit="m",
        min=0.1,
        max=20.0,
        step=0.1,
    )


@dataclass(frozen=True)
class CostmapParams:
    """Inflated costmap (costmap_2d ``inflation_layer``)."""

    enabled: bool = param(
        True,
        doc="plan on the inflated costmap (fix 3); off = raw walls only",
        node=NODE_INFLATION,
    )
    inflation_radius: float = param(
        0.55,
        doc="distance at which the inflated cost reaches 0",
        unit="m",
        min=0.0,
        max=3.0,
        step=0.05,
        node=NODE_INFLATION,
    )
    cost_scaling_factor: float = param(
        10.0,
        doc="exponential decay rate of the inflated cost",
        unit="1/m",
        min=0.0,
        max=50.0,
        step=0.5,
        node=NODE_INFLATION,
    )
    safety_margin: float = param(
        0.05,
        doc="added to the robot radius for the inscribed (impassable) zone",
        unit="m",
        min=0.0,
        max=1.0,
        step=0.01,
        node=NODE_INFLATION,
    )
    lethal_threshold: int = param(
        65,
        doc="occupancy (0-100) at or above which a map cell is lethal",
        min=1,
        max=100,
        step=1,
        node=NODE_INFLATION,
    )
    unknown_mode: str = param(
        "lethal",
        doc="unknown cells: keep as unknown (255), treat as lethal, or as free",
        choices=("unknown", "lethal", "free"),
        node=NODE_INFLATION,
    )


@dataclass(frozen=True)
class ObstacleLayerParams:
    """Laser obstacle layer of the global costmap (Nav2 / costmap_2d ``ObstacleLayer``)."""

    use_obstacle_layer: bool = param(
        False,
        doc="keep a laser obstacle layer in the planning costmap (marks hits, clears by ray "
        "tracing; Nav2's obstacle_layer.enabled); off = plan on the map, plus this scan on "
        "a blocked path",
    )
    update_frequency: float = param(
        5.0,
        doc="costmap update rate: the latest scan goes into the layer this often "
        "(Nav2's update_frequency, observation_persistence 0); 0 = every scan",
        unit="Hz",
        min=0.0,
        max=100.0,
        step=0.5,
    )
    combination_method: int = param(
        1,
        doc="into the map: 0 overwrite (seen free clears a map wall), 1 max, "
        "2 max without overwriting unknown",
        choices=(0, 1, 2),
    )
    footprint_clearing_enabled: bool = param(
        True, doc="clear the layer's cells under the robot's footprint"
    )
    marking: bool = param(True, doc="laser hits mark obstacles")
    clearing: bool = param(True, doc="laser beams clear the cells they pass through")
    obstacle_max_range: float = param(
        2.5,
        doc="mark hits nearer than this to the sensor",
        unit="m",
        min=0.0,
        max=50.0,
        step=0.1,
    )
    obstacle_min_range: float = param(
        0.0, doc="mark hits at least this far", unit="m", min=0.0, max=10.0, step=0.05
    )
    raytrace_max_range: float = param(
        3.0,
        doc="clear along each beam up to this distance",
        unit="m",
        min=0.0,
        max=50.0,
        step=0.1,
    )
    raytrace_min_range: float = param(
        0.0, doc="clear from this distance on", unit="m", min=0.0, max=10.0, step=0.05
    )
    inf_is_valid: bool = param(
        False, doc="a reading of +inf (nothing hit) clears its beam to range_max"
    )
    track_unknown_space: bool = param(
        False,
        doc="unseen layer cells stay unknown (255), so an unknown map stays unknown until "
        "seen; off = the layer starts free",
    )
    rolling_window: bool = param(
        False, doc="the layer remembers only a window of width x height around the robot"
    )
    width: float = param(5.0, doc="rolling window width", unit="m", min=0.5, max=100.0, step=0.5)
    height: float = param(5.0, doc="rolling window height", unit="m", min=0.5, max=100.0, step=0.5)


@dataclass(frozen=True)
class LocalPlannerParams:
    """APF local controller (the seed's ``apf_local`` node)."""

    controller_frequency: float = param(
        20.0,
        doc="control rate (move_base/Nav2 name); the simulator steps at 1/controller_frequency",
        unit="Hz",
        min=2.0,
        max=200.0,
        step=1.0,
    )
    att_gain: float = param(
        1.5,
        doc="attractive gain k_att towards the lookahead point",
        min=0.0,
        max=20.0,
        step=0.1,
    )
    rep_gain: float = param(8.0, doc="repulsive gain eta (Khatib)", min=0.0, max=100.0, step=0.5)
    rho0: float = param(
        0.45,
        doc="repulsion influence distance rho0 (from the robot's surface)",
        unit="m",
        min=0.05,
        max=3.0,
        step=0.01,
    )
    lookahead: float = param(
        0.5,
        doc="lookahead distance along the A* path",
        unit="m",
        min=0.05,
        max=5.0,
        step=0.05,
    )
    max_speed: float = param(
        0.25,
        doc="forward speed limit of the commands",
        unit="m/s",
        min=0.01,
        max=2.0,
        step=0.01,
    )
    visible_lookahead: bool = param(
        True,
        doc="aim at the farthest path point within the lookahead that the body reaches in a"
        " straight line (clearing the laser points by collision_margin), not across a corner",
    )
    visible_lookahead_predicted: bool = param(
        False,
        doc="visible_lookahead's line of sight also counts the tracked movers' predicted rims"
        " (where each will be at its closest approach); off = the laser hits only (where"
        " everything is now)",
    )
    use_velocity_scaled_lookahead_dist: bool = param(
        False,
        doc="lookahead = |v| lookahead_time clamped to [min_lookahead_dist, max_lookahead_dist]"
        " (Nav2 RPP), instead of the fixed lookahead",
    )
    lookahead_time: float = param(
        1.5,
        doc="with use_velocity_scaled_lookahead_dist: the lookahead is the distance driven in"
        " this time",
        unit="s",
        min=0.05,
        max=5.0,
        step=0.05,
    )
    min_lookahead_dist: float = param(
        0.3,
        doc="with use_velocity_scaled_lookahead_dist: the shortest lookahead",
        unit="m",
        min=0.05,
        max=5.0,
        step=0.05,
    )
    max_lookahead_dist: float = param(
        0.9,
        doc="with use_velocity_scaled_lookahead_dist: the longest lookahead",
        unit="m",
        min=0.05,
        max=10.0,
        step=0.05,
    )
    adaptive_rho0: bool = param(
        True, doc="in passages narrower than 2 rho0, shrink rho0 to the planned clearance"
    )
    follow_path: bool = param(
        True, doc="attract to the path's lookahead point (fix 1); off = pure APF to the goal"
    )
    att_conic_distance: float = param(
        1.0,
        doc="beyond this distance the attraction stops growing (conic)",
        unit="m",
        min=0.05,
        max=10.0,
        step=0.05,
    )
    max_force: float = param(
        5.0, doc="clip the total force norm to this", min=0.1, max=100.0, step=0.1
    )
    goal_factor: str = param(
        "exp",
        doc="GNRON repulsion factor near the goal (fix 2)",
        choices=("off", "exp", "ge_cui"),
    )
    alpha_goal: float = param(
        4.0,
        doc="exp factor rate: rep *= 1 - exp(-alpha_goal d_goal^2)",
        unit="1/m^2",
        min=0.01,
        max=100.0,
        step=0.1,
    )
    ge_cui_n: float = param(
        2.0, doc="Ge-Cui exponent n: rep *= d_goal^n", min=0.5, max=5.0, step=0.1
    )
    final_approach_radius: float = param(
        0.15,
        doc="direct servo to the goal inside this radius (fix 2; 0 = off)",
        unit="m",
        min=0.0,
        max=1.0,
        step=0.01,
    )
    use_lowpass: bool = param(True, doc="low-pass filter the commands (fix 4)")
    alpha: float = param(
        0.4,
        doc="low-pass coefficient: out = a*target + (1-a)*prev",
        min=0.01,
        max=1.0,
        step=0.01,
    )
    use_pid: bool = param(True, doc="steer with the heading PID (fix 4); off = bang-bang")
    heading_kp: float = param(
        2.5, doc="heading PID proportional gain", unit="1/s", min=0.0, max=20.0, step=0.1
    )
    heading_ki: float = param(
        0.0, doc="heading PID integral gain", unit="1/s^2", min=0.0, max=10.0, step=0.05
    )
    heading_kd: float = param(0.15, doc="heading PID derivative gain", min=0.0, max=5.0, step=0.01)
    rotate_in_place_angle: float = param(
        1.2,
        doc="rotate in place when the heading error exceeds this (below it the robot turns"
        " while driving at cos(error) of the speed)",
        unit="rad",
        min=0.1,
        max=3.14,
        step=0.05,
    )
    xy_goal_tolerance: float = param(
        0.1,
        doc="goal checker: position tolerance (Nav2 name)",
        unit="m",
        min=0.01,
        max=1.0,
        step=0.01,
    )
    yaw_goal_tolerance: float = param(
        0.25,
        doc="goal checker: heading tolerance when the goal has a yaw",
        unit="rad",
        min=0.01,
        max=3.14,
        step=0.01,
    )

    # ---- speed regulation (Nav2 Regulated Pure Pursuit's names; planner/control/regulation)
    use_regulated_linear_velocity_scaling: bool = param(
        True, doc="slow down in tight turns: radius of the arc to the lookahead point"
    )
    regulated_linear_scaling_min_radius: float = param(
        0.9,
        doc="below this turning radius the speed scales by radius / min_radius",
        unit="m",
        min=0.05,
        max=5.0,
        step=0.05,
    )
    regulated_linear_scaling_min_speed: float = param(
        0.25,
        doc="the curvature and proximity scalings never go below this speed",
        unit="m/s",
        min=0.0,
        max=2.0,
        step=0.01,
    )
    use_cost_regulated_linear_velocity_scaling: bool = param(
        True, doc="slow down near obstacles (laser distance to the footprint)"
    )
    cost_scaling_dist: float = param(
        0.6,
        doc="below this obstacle distance the speed scales by gain * d / cost_scaling_dist",
        unit="m",
        min=0.01,
        max=3.0,
        step=0.05,
    )
    cost_scaling_gain: float = param(
        1.0, doc="gain of the proximity scaling (<= 1)", min=0.0, max=1.0, step=0.05
    )
    use_approach_linear_velocity_scaling: bool = param(True, doc="slow down when the goal is near")
    approach_velocity_scaling_dist: float = param(
        0.6,
        doc="within this remaining path length the speed scales by d_goal / dist",
        unit="m",
        min=0.01,
        max=5.0,
        step=0.05,
    )
    min_approach_linear_velocity: float = param(
        0.1,
        doc="the approach scaling never goes below this speed (keep it above stuck_speed)",
        unit="m/s",
        min=0.0,
        max=1.0,
        step=0.01,
    )
    # ---- collision prediction (planner/control/collision)
    use_collision_detection: bool = param(
        True, doc="forward-simulate each command; slow down or stop before a contact"
    )
    max_allowed_time_to_collision_up_to_carrot: float = param(
        1.5,
        doc="horizon of the forward simulation",
        unit="s",
        min=0.1,
        max=5.0,
        step=0.1,
    )
    simulation_time_step: float = param(
        0.1, doc="step of the forward simulation", unit="s", min=0.02, max=0.5, step=0.01
    )
    collision_rollout: str = param(
        "path",
        doc="forward simulation: path = follow the path after the first step, as the controller"
        " will; twist = hold the command for the whole horizon",
        choices=("path", "twist"),
    )
    collision_margin: float = param(
        0.03,
        doc="a predicted footprint clearance below this is a contact (stop / approach)",
        unit="m",
        min=0.0,
        max=0.5,
        step=0.01,
    )
    slowdown_margin: float = param(
        0.15,
        doc="a predicted clearance below this slows the robot by slowdown_ratio",
        unit="m",
        min=0.0,
        max=1.0,
        step=0.01,
    )
    slowdown_ratio: float = param(
        0.6, doc="speed factor of the slowdown behaviour", min=0.0, max=1.0, step=0.05
    )
    # ---- moving obstacles (planner/navigation/tracking)
    use_obstacle_tracking: bool = param(
        True, doc="track moving laser clusters and avoid their predicted positions"
    )
    cluster_tolerance: float = param(
        0.15,
        doc="laser hits closer than this (plus 2% of the range) form one cluster",
        unit="m",
        min=0.01,
        max=1.0,
        step=0.01,
    )
    max_obstacle_size: float = param(
        1.0,
        doc="wider clusters are not tracked (walls)",
        unit="m",
        min=0.1,
        max=5.0,
        step=0.05,
    )
    min_obstacle_speed: float = param(
        0.15,
        doc="tracks slower than this count as static",
        unit="m/s",
        min=0.0,
        max=2.0,
        step=0.01,
    )
    max_obstacle_speed: float = param(
        1.5,
        doc="fastest obstacle the tracker follows (association gate)",
        unit="m/s",
        min=0.1,
        max=5.0,
        step=0.1,
    )
    track_timeout: float = param(
        0.5,
        doc="a track unseen for this long is dropped",
        unit="s",
        min=0.05,
        max=5.0,
        step=0.05,
    )

    @property
    def dt(self) -> float:
        """The control period, s (``1 / controller_frequency``)."""
        return 1.0 / self.controller_frequency


@dataclass(frozen=True)
class RecoveryParams:
    """Stuck detection and progress checking (part of ``apf_local``)."""

    stuck_detection: bool = param(True, doc="detect being stuck and force a replan (fix 1)")
    stuck_speed: float = param(
        0.05,
        doc="below this speed the robot may be stuck",
        unit="m/s",
        min=0.0,
        max=0.5,
        step=0.01,
    )
    stuck_time: float = param(
        2.0,
        doc="slow and without progress for this long = stuck",
        unit="s",
        min=0.1,
        max=30.0,
        step=0.1,
    )
    stuck_progress: float = param(
        0.1,
        doc="moving less than this during stuck_time counts as no progress",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.01,
    )
    max_stuck_replans: int = param(
        8, doc="give up (status stuck) after this many stuck events", min=1, max=100, step=1
    )
    escape_lookahead_gain: float = param(
        2.0,
        doc="after a stuck event, multiply the lookahead by this for a while",
        min=1.0,
        max=10.0,
        step=0.1,
    )
    escape_rep_scale: float = param(
        0.3,
        doc="... and scale the repulsion by this, so the planned path leads the way out",
        min=0.0,
        max=1.0,
        step=0.05,
    )
    mark_traps: bool = param(
        True,
        doc="on a stuck event, mark the path just ahead as a virtual obstacle and replan",
        node=NODE_GLOBAL,
    )
    trap_radius: float = param(
        0.25,
        doc="radius of each virtual obstacle marked at a trap",
        unit="m",
        min=0.05,
        max=2.0,
        step=0.05,
        node=NODE_GLOBAL,
    )
    traps_only_when_blocked: bool = param(
        True,
        doc="mark a trap only where the laser sees the path ahead narrower than the body"
        " (a gap the robot fits through is no trap); off = wherever the robot got stuck",
        node=NODE_GLOBAL,
    )
    required_movement_radius: float = param(
        0.5, doc="progress checker: move this far ...", unit="m", min=0.01, max=5.0, step=0.05
    )
    movement_time_allowance: float = param(
        10.0,
        doc="... within this time (Nav2 progress checker)",
        unit="s",
        min=0.5,
        max=120.0,
        step=0.5,
    )


@dataclass(frozen=True)
class RobotParams:
    """Differential-drive robot (TurtleBot3 Burger-like)."""

    robot_radius: float = param(
        0.105,
        doc="circular footprint radius (used when footprint is [])",
        unit="m",
        min=0.02,
        max=1.0,
        step=0.005,
    )
    footprint: str = param(
        NO_FOOTPRINT,
        doc="polygon [[x, y], ...] in the robot frame (m, x forward); [] = the robot_radius disc",
        unit="m",
        parse=lambda value, name: parse_footprint(value, key=name),
    )
    footprint_padding: float = param(
        0.0,
        doc="grow the footprint by this for planning (costmap_2d padFootprint; Nav2 uses 0.01)",
        unit="m",
        min=0.0,
        max=0.5,
        step=0.005,
    )
    max_vel_x: float = param(
        0.26, doc="hardware forward speed limit", unit="m/s", min=0.01, max=3.0, step=0.01
    )
    min_vel_x: float = param(
        -0.1,
        doc="hardware reverse speed limit (negative)",
        unit="m/s",
        min=-2.0,
        max=0.0,
        step=0.01,
    )
    max_vel_theta: float = param(
        2.84, doc="hardware turn-rate limit", unit="rad/s", min=0.1, max=10.0, step=0.05
    )
    acc_lim_x: float = param(
        2.5, doc="linear acceleration limit", unit="m/s^2", min=0.05, max=20.0, step=0.05
    )
    decel_lim_x: float = param(
        2.5,
        doc="linear deceleration limit (magnitude)",
        unit="m/s^2",
        min=0.05,
        max=20.0,
        step=0.05,
    )
    acc_lim_theta: float = param(
        3.2, doc="angular acceleration limit", unit="rad/s^2", min=0.1, max=50.0, step=0.1
    )


@dataclass(frozen=True)
class LaserParams:
    """Simulated 2-D laser (an LDS-01-like scanner); simulation only (the ``simulation`` node)."""

    num_beams: int = param(360, doc="beams per scan", min=8, max=2048, step=1, node=NODE_SIM)
    range_min: float = param(
        0.12, doc="closest valid range", unit="m", min=0.0, max=1.0, step=0.01, node=NODE_SIM
    )
    range_max: float = param(
        3.5, doc="farthest valid range", unit="m", min=0.5, max=30.0, step=0.1, node=NODE_SIM
    )
    noise_std: float = param(
        0.01,
        doc="Gaussian range noise (one seeded RNG)",
        unit="m",
        min=0.0,
        max=0.2,
        step=0.005,
        node=NODE_SIM,
    )
    angle_min: float = param(
        -math.pi,
        doc="first beam angle, from the sensor's forward axis (LaserScan.angle_min)",
        unit="rad",
        min=-math.pi,
        max=math.pi,
        step=0.01,
        node=NODE_SIM,
    )
    angle_max: float = param(
        math.pi,
        doc="end of the field of view (a beam, or exclusive for a full 2*pi turn)",
        unit="rad",
        min=-math.pi,
        max=math.pi,
        step=0.01,
        node=NODE_SIM,
    )
    dropout_probability: float = param(
        0.0,
        doc="chance that a beam returns nothing (reads NaN, REP 117); 0 draws no random numbers",
        min=0.0,
        max=0.9,
        step=0.01,
        node=NODE_SIM,
    )
    laser_offset_x: float = param(
        0.0,
        doc="sensor mounting offset ahead of base_link (base_link -> base_scan)",
        unit="m",
        min=-1.0,
        max=1.0,
        step=0.005,
        node=NODE_SIM,
    )
    laser_offset_y: float = param(
        0.0,
        doc="sensor mounting offset to the left of base_link",
        unit="m",
        min=-1.0,
        max=1.0,
        step=0.005,
        node=NODE_SIM,
    )
    laser_offset_yaw: float = param(
        0.0,
        doc="sensor mounting yaw relative to base_link",
        unit="rad",
        min=-math.pi,
        max=math.pi,
        step=0.01,
        node=NODE_SIM,
    )


@dataclass(frozen=True)
class SimulationParams:
    """Simulator loop; simulation only (the ``simulation`` node)."""

    time_limit: float = param(
        120.0,
        doc="time limit per goal (a new goal restarts the clock); with time_limit_factor "
        "above 0 the floor of the plan-scaled limit",
        unit="s",
        min=1.0,
        max=3600.0,
        step=1.0,
        node=NODE_SIM,
    )
    time_limit_factor: float = param(
        3.0,
        doc="per goal, time limit = max(time_limit, factor x planned path length / "
        "max speed); 0 = time_limit alone",
        min=0.0,
        max=100.0,
        step=0.5,
        node=NODE_SIM,
    )
    seed: int = param(
        0, doc="seed of the one RNG (laser noise)", min=0, max=2**31 - 1, step=1, node=NODE_SIM
    )
    mapless_fill: str = param(
        "free",
        doc="a scenario with map: none gives the robot an all-free or an all-unknown map",
        choices=("free", "unknown"),
        node=NODE_SIM,
    )
