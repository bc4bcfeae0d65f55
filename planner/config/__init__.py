"""The parameter tree: every tunable declared once (default, bounds, unit, doc), its names
(``node.key``, aliases) and its YAML layouts.

Layer 1: imports only ``planner.errors``, ``planner.fileio`` and ``planner.types``.
"""
