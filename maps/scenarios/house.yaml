name: house
description: The seed's validation map - a small multi-room house (10 x 8 m). Kitchen to bathroom through two doors.
map: ../house.yaml
start: [-3.8, -0.4, 0.0]
goal: [3.3, -1.8]
simulation:
  seed: 0
  time_limit: 90.0
