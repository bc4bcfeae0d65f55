name: unmapped_box
description: The corridor with a box nobody mapped. The robot plans straight through it, its laser sees the box, the obstacle layer marks it and A* replans round it (obstacle_layer on; unmapped_box_off has the layer off).
map: ../corridor.yaml
start: [1.0, 1.2, 0.0]
goal: [19.0, 1.2]
unmapped_obstacles:
  - {shape: box, center: [10.0, 0.8], size: [0.6, 0.8]}
simulation:
  seed: 0
  time_limit: 150.0
params:
  obstacle_layer: {use_obstacle_layer: true}
