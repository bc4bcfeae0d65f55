# Parameters for a 2 m/s robot (the default footprint: a 0.105 m disc, 2.84 rad/s) driving
# mapless through BARN-style clutter, found by the project's Auto-tune:
#
#   hybrid-planner bench tune --nav --mode mapless --speed 2.0 \
#       --nav-space maps/sweeps/barn_fast_space.yaml --worlds 10 --trials 40 --workers 2
#
# Trained on worlds 0-9 of BARN suite seed 1 (held out: worlds 10-19 of seed 1); never on
# bench nav's test suite (seed 0). Validate with
#
#   hybrid-planner bench nav --suite barn --modes mapless --speeds 2.0 --fixes on \
#       --worlds 300 --workers 2 --params maps/params/barn_mapless_2ms.yaml
#
# (figures in the README). Study: 40 trials (TPE, sampler seed 0), best trial 31; held out,
# the defaults reach 10/10 in 19.1 s on average, these 10/10 in 9.3 s.
apf_local:
  use_cost_regulated_linear_velocity_scaling: true
  cost_scaling_dist: 0.222
  regulated_linear_scaling_min_radius: 0.523
  regulated_linear_scaling_min_speed: 0.763
  slowdown_ratio: 0.883
  alpha: 0.796
  rep_gain: 1.098
  lookahead: 0.702
  rotate_in_place_angle: 1.283
  heading_kp: 1.916
