"""Hybrid Planner Studio's headless core: maps, costmap, A*, APF, simulator.

Importable without viser or any UI package.
"""

__version__ = "0.1.0"
