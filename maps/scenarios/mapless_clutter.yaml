name: mapless_clutter
description: No prior map (map none, all unknown) through a cluttered field. The obstacle layer builds the costmap from the laser (track_unknown_space, inf_is_valid), A* plans through unknown space and replans as it sees (obstacle_layer on; mapless_clutter_off has the layer off).
world: ../clutter.yaml
map: none
start: [1.0, 3.0, 0.0]
goal: [11.0, 3.0]
simulation:
  seed: 0
  time_limit: 120.0
  mapless_fill: unknown
params:
  astar_global: {allow_unknown: true}
  inflation_layer: {unknown_mode: unknown}
  obstacle_layer: {use_obstacle_layer: true, track_unknown_space: true, inf_is_valid: true}
