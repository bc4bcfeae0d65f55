"""Local control: APF forces, the controller (``compute_velocity_commands``), goal and
progress checkers, the heading PID and the robot's kinematic limits.

Layer 3: imports ``world`` and below (never ``planning``).
"""
