# Auto-tuning the seed's five parameters (maps/sweeps/seed_example.yaml's grid, as ranges)
# with Optuna on four bundled scenarios, one held out. Run it with
#   hybrid-planner tune maps/sweeps/seed_tune.yaml --trials 30 --out tune-seed
# (re-running the same command resumes; see planner/tuning/tune_spec.py for the format).
name: seed_tune
description: APF gains, repulsion distance, lookahead and A* weight, searched by TPE
scenarios:                       # the tuning suite, relative to this file
  - ../scenarios/house.yaml
  - ../scenarios/u_trap.yaml
  - ../scenarios/wall_goal.yaml
  - ../scenarios/dynamic_corridor.yaml
held_out:                        # scored once at the end, never seen by the search
  - ../scenarios/corridor.yaml
repeats: 2                       # seeds: each scenario's seed + 0, 1
space:
  apf_local.att_gain: {low: 1.0, high: 2.0}
  apf_local.rep_gain: {low: 4.0, high: 12.0, log: true}
  apf_local.rho0: {low: 0.35, high: 0.45}
  apf_local.lookahead: {low: 0.5, high: 0.8}
  astar_global.weight: [1.0, 1.1]
  apf_local.use_lowpass: [true, false]        # a switch of the fixes
objective: lexicographic         # success rate first, then mean time to goal
clearance_floor: 0.02            # m: a run that came closer counts as failed
