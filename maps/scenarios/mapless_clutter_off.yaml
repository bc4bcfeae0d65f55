name: mapless_clutter_off
description: Mapless through the clutter with the obstacle layer off - A* plans on the unknown map and the scan of the moment, the APF field does the rest (compare mapless_clutter).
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
