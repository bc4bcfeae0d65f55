"""The ``hybrid-planner`` command: one module per subcommand, one error handler.

Layer 8 (top): imports anything in ``planner``.
"""
