"""Benchmark commands: A* against its peers, and the simulator's speed.

Layer 6: imports ``sim`` and below.
"""
