name: door_closed_off
description: The closed door with the obstacle layer off - each replan sees only the current scan, so the robot keeps coming back to the door (compare door_closed).
world: ../house_door_closed.yaml
map: ../house.yaml
start: [-3.8, -0.4, 0.0]
goal: [3.3, -1.8]
simulation:
  seed: 0
  time_limit: 150.0
params:
  astar_global: {planner_frequency: 1.0}
