name: door_closed
description: The house map shows the kitchen door to the living room open; in the world it is closed. The laser sees the door, the obstacle layer keeps it, and A* replans through the bedroom (obstacle_layer on; door_closed_off has the layer off).
world: ../house_door_closed.yaml
map: ../house.yaml
start: [-3.8, -0.4, 0.0]
goal: [3.3, -1.8]
simulation:
  seed: 0
  time_limit: 150.0
params:
  astar_global: {planner_frequency: 1.0}
  obstacle_layer: {use_obstacle_layer: true}
