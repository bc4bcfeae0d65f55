# Parameters for a 1 m/s robot (the default footprint: a 0.105 m disc, 2.84 rad/s) driving
# mapless through BARN-style clutter, found by the project's Auto-tune with BARN's metric
# as the objective:
#
#   hybrid-planner bench tune --nav --mode mapless --speed 1.0 --suite-seed 1 \
#       --nav-space maps/sweeps/barn_space_1ms.yaml --worlds 20 --trials 50 \
#       --workers 2 --objective barn
#
# Trained on worlds 0-19 of BARN suite seed 1 (held out: worlds 20-39 of seed 1); never on
# bench nav's test suite (seed 0). Validate with
#
#   hybrid-planner bench nav --suite barn --modes mapless --speeds 1.0 --fixes on \
#       --worlds 300 --workers 2 --params maps/params/barn_mapless_1ms.yaml
#
# (figures in the README). Study: 50 trials (TPE, sampler seed 0), best trial 44. Held out,
# the BARN metric is 0.3881 (20/20 in 11.3 s on average) against 0.1990 for the defaults
# (20/20 in 29.2 s); at a 1 m/s cap the metric cannot pass 0.5. Against the defaults: a much
# stronger pull (att_gain) and weaker push (rep_gain), a regulated speed that stays near
# the cap (minimum 0.93 m/s, slowdown ratio 0.95), and rotating in place above 56 degrees
# of heading error instead of 69.
apf_local:
  use_cost_regulated_linear_velocity_scaling: true
  cost_scaling_dist: 0.467369
  regulated_linear_scaling_min_radius: 0.608522
  regulated_linear_scaling_min_speed: 0.928786
  slowdown_ratio: 0.946409
  alpha: 0.653518
  rep_gain: 0.685647
  att_gain: 3.58489
  lookahead: 0.480615
  rotate_in_place_angle: 0.972988
  heading_kp: 2.83453
  heading_kd: 0.196411
  max_allowed_time_to_collision_up_to_carrot: 1.98534
