# Parameters for a 2 m/s robot (the default footprint: a 0.105 m disc, 2.84 rad/s) driving
# mapless through BARN-style clutter, found by the project's Auto-tune:
#
#   hybrid-planner bench tune --nav --mode mapless --speed 2.0 --suite-seed 1 \
#       --nav-space maps/sweeps/barn_fast_space_2ms.yaml --worlds 20 --trials 50 --workers 2
#
# Trained on worlds 0-19 of BARN suite seed 1 (held out: worlds 20-39 of seed 1); never on
# bench nav's test suite (seed 0). Validate with
#
#   hybrid-planner bench nav --suite barn --modes mapless --speeds 2.0 --fixes on \
#       --worlds 300 --workers 2 --params maps/params/barn_mapless_2ms.yaml
#
# (figures in the README). Study: 50 trials (TPE, sampler seed 0), best trial 49; held out,
# the defaults reach 19/20 in 22.4 s on average, these 20/20 in 12.3 s. The earlier file
# (maps/sweeps/barn_fast_space.yaml, 10 worlds, 40 trials) got 0.364 on the test suite.
# What changed most: a shorter collision horizon (1.05 s instead of 1.5 s: still longer
# than braking from 2 m/s at 2.5 m/s^2, 0.8 s), a stronger pull (att_gain), a weaker push
# (rep_gain) and a higher rotate-in-place angle (the robot turns while driving up to 86 deg).
apf_local:
  use_cost_regulated_linear_velocity_scaling: true
  cost_scaling_dist: 0.104377
  regulated_linear_scaling_min_radius: 0.392345
  regulated_linear_scaling_min_speed: 1.0147
  slowdown_ratio: 0.769781
  alpha: 0.713574
  rep_gain: 0.532562
  att_gain: 3.15821
  lookahead: 0.57297
  rotate_in_place_angle: 1.49345
  heading_kp: 2.32697
  heading_kd: 0.214298
  max_allowed_time_to_collision_up_to_carrot: 1.0462
