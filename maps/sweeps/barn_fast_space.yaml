# Search space for `hybrid-planner bench tune --nav --mode mapless --speed 2.0 --nav-space
# maps/sweeps/barn_fast_space.yaml`: the regulation, prediction and field parameters that set
# how fast a 2 m/s robot drives through BARN clutter (tuned on training suite 1; bench nav
# tests on suite 0).
space:
  apf_local.use_cost_regulated_linear_velocity_scaling: [true, false]
  apf_local.cost_scaling_dist: {low: 0.1, high: 0.6}
  apf_local.regulated_linear_scaling_min_radius: {low: 0.1, high: 0.9}
  apf_local.regulated_linear_scaling_min_speed: {low: 0.25, high: 1.0}
  apf_local.slowdown_ratio: {low: 0.5, high: 1.0}
  apf_local.alpha: {low: 0.3, high: 0.9}
  apf_local.rep_gain: {low: 1.0, high: 10.0, log: true}
  apf_local.lookahead: {low: 0.3, high: 1.0}
  apf_local.rotate_in_place_angle: {low: 0.6, high: 1.6}
  apf_local.heading_kp: {low: 1.5, high: 6.0}
