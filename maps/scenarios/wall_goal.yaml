name: wall_goal
description: The goal lies 0.3 m from a wall (GNRON). Without the goal factor the wall's repulsion holds the robot short of the goal.
map: ../wall_goal.yaml
start: [0.9, 2.0, 0.0]
goal: [5.3, 2.0]
simulation:
  seed: 0
  time_limit: 60.0
