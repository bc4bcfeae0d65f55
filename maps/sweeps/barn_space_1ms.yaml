# Search space of maps/params/barn_mapless_1ms.yaml: `hybrid-planner bench tune --nav --mode
# mapless --speed 1.0 --suite-seed 1 --nav-space maps/sweeps/barn_space_1ms.yaml --worlds 20
# --trials 50 --workers 2 --objective barn`. The wide ranges of barn_fast_space.yaml, plus
# the attraction gain, the heading PID's derivative gain and the collision horizon (as in
# barn_fast_space_2ms.yaml).
space:
  apf_local.use_cost_regulated_linear_velocity_scaling: [true, false]
  apf_local.cost_scaling_dist: {low: 0.1, high: 0.6}
  apf_local.regulated_linear_scaling_min_radius: {low: 0.1, high: 0.9}
  apf_local.regulated_linear_scaling_min_speed: {low: 0.25, high: 1.0}
  apf_local.slowdown_ratio: {low: 0.5, high: 1.0}
  apf_local.alpha: {low: 0.3, high: 1.0}
  apf_local.rep_gain: {low: 0.5, high: 10.0, log: true}
  apf_local.att_gain: {low: 0.8, high: 4.0}
  apf_local.lookahead: {low: 0.3, high: 1.0}
  apf_local.rotate_in_place_angle: {low: 0.6, high: 1.6}
  apf_local.heading_kp: {low: 1.5, high: 6.0}
  apf_local.heading_kd: {low: 0.0, high: 0.4}
  apf_local.max_allowed_time_to_collision_up_to_carrot: {low: 0.8, high: 2.0}
