"""Global planning: ``create_plan`` / ``GlobalPlanner`` over the grid search kernel (A* and
JPS+ in one numba kernel), its open lists and jump tables.

Layer 3: imports ``world`` and below.
"""
