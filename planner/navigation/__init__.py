"""The navigation core that the simulator and the ROS nodes both run: replan policy,
blocked-path test, planning on the observed map, recovery (stuck escapes, traps) and the
clearance figures.

Layer 4: imports ``planning``, ``control`` and below.
"""
