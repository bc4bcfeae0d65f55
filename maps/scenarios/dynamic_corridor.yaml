name: dynamic_corridor
description: A 2.4 m corridor crossed by a moving obstacle. The laser sees it on the path; replanning is throttled.
map: ../dynamic_corridor.yaml
start: [1.0, 1.6, 0.0]
goal: [11.0, 1.6]
simulation:
  seed: 0
  time_limit: 120.0
dynamic_obstacles:
  - radius: 0.25
    waypoints: [[5.0, 0.55], [5.0, 2.65]]
    speed: 0.2
    loop: false
  - radius: 0.2
    waypoints: [[8.0, 2.6], [8.0, 0.6]]
    speed: 0.16
    loop: false
