name: narrow_gap
description: A rectangular robot (0.5 m x 0.24 m) turns to pass a 0.5 m gap in a wall. With its polygon footprint the planner keeps the inscribed radius (0.12 m) from the walls and the robot fits once aligned; as the disc around it (circumscribed radius 0.28 m) it would not fit, and no path is found.
map: ../narrow_gap.yaml
start: [1.5, 1.0, 1.5708]
goal: [4.8, 3.0]
simulation:
  seed: 0
  time_limit: 90.0
params:
  apf_local:
    footprint: '[[0.25, 0.12], [-0.25, 0.12], [-0.25, -0.12], [0.25, -0.12]]'
