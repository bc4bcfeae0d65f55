name: corridor
description: A long 1.6 m corridor. Shows zig-zag and speed along walls.
map: ../corridor.yaml
start: [1.0, 1.2, 0.0]
goal: [19.0, 1.2]
simulation:
  seed: 0
  time_limit: 150.0
