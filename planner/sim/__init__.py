"""The simulated robot and runs: kinematics, laser, the simulator, its background runner,
scenarios and run metrics.

Layer 5: imports ``navigation`` and below.
"""
