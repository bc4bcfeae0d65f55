# Parameters for a 2 m/s robot (the default footprint: a 0.105 m disc, 2.84 rad/s) driving
# mapless through BARN-style clutter, found by the project's Auto-tune with BARN's metric
# as the objective:
#
#   hybrid-planner bench tune --nav --mode mapless --speed 2.0 --suite-seed 1 \
#       --nav-space maps/sweeps/barn_fast_space_2ms.yaml --worlds 20 --trials 50 \
#       --workers 2 --objective barn
#
# Trained on worlds 0-19 of BARN suite seed 1 (held out: worlds 20-39 of seed 1); never on
# bench nav's test suite (seed 0). Validate with
#
#   hybrid-planner bench nav --suite barn --modes mapless --speeds 2.0 --fixes on \
#       --worlds 300 --workers 2 --params maps/params/barn_mapless_2ms.yaml
#
# (figures in the README). Study: 50 trials (TPE, sampler seed 0), best trial 29. Held out,
# the BARN metric is 0.3955 (20/20 in 11.0 s on average); the defaults get 0.2599 (20/20 in
# 23.3 s) and the previous file, tuned for success rate then time, 0.3713 (20/20). Against
# the defaults: a shorter collision horizon (1.02 s instead of 1.5 s: still longer than
# braking from 2 m/s at 2.5 m/s^2, 0.8 s), a much stronger pull (att_gain) and weaker push
# (rep_gain), a proximity slowdown only within 0.14 m, and turning while driving up to
# 77 degrees of heading error.
apf_local:
  use_cost_regulated_linear_velocity_scaling: true
  cost_scaling_dist: 0.139417
  regulated_linear_scaling_min_radius: 0.30552
  regulated_linear_scaling_min_speed: 0.984119
  slowdown_ratio: 0.808624
  alpha: 0.69691
  rep_gain: 0.524941
  att_gain: 3.68081
  lookahead: 0.653717
  rotate_in_place_angle: 1.33575
  heading_kp: 2.23775
  heading_kd: 0.336942
  max_allowed_time_to_collision_up_to_carrot: 1.02135
