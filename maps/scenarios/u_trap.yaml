name: u_trap
description: A U-shaped trap between start and goal. Pure APF (attraction straight to the goal) is caught inside the U; the hybrid follows the A* corridor around it.
map: ../u_trap.yaml
start: [1.2, 3.0, 0.0]
goal: [6.6, 3.0]
simulation:
  seed: 0
  time_limit: 90.0
