# The seed's validation sweep: the five gains the seed tuned by hand, around their defaults,
# on every bundled scenario, two seeds each. Run it with
#   hybrid-planner sweep maps/sweeps/seed_example.yaml --out sweep-seed_example
# (re-running the same command resumes; see planner/tuning/sweep.py for the format).
name: seed_example
description: APF gains, repulsion distance, lookahead and A* weight around the defaults
scenarios:                       # relative to this file
  - ../scenarios/house.yaml
  - ../scenarios/u_trap.yaml
  - ../scenarios/wall_goal.yaml
  - ../scenarios/corridor.yaml
  - ../scenarios/dynamic_corridor.yaml
repeats: 2                       # seeds: each scenario's seed + 0, 1
grid:                            # full factorial: 3 x 3 x 2 x 2 x 2 = 72 combinations
  apf_local.att_gain: [1.0, 1.5, 2.0]
  apf_local.rep_gain: [4.0, 8.0, 12.0]
  apf_local.rho0: [0.35, 0.45]
  apf_local.lookahead: [0.5, 0.8]
  astar_global.weight: [1.0, 1.1]
rank_by: [-success_rate, -min_clearance_mean, time_to_goal_mean]   # '-' = larger is better
