name: unmapped_box_off
description: The unmapped box in the corridor with the obstacle layer off - the planner knows only the map and this scan on a blocked path (compare unmapped_box).
map: ../corridor.yaml
start: [1.0, 1.2, 0.0]
goal: [19.0, 1.2]
unmapped_obstacles:
  - {shape: box, center: [10.0, 0.8], size: [0.6, 0.8]}
simulation:
  seed: 0
  time_limit: 150.0
