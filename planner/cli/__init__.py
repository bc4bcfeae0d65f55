"""The ``hybrid-planner`` command: one module per subcommand, one error handler.

``main`` (the console script: builds the parser, runs the command), ``common`` (the error
handler ``run_command``, ``--set``, JSON output), ``plan``, ``run``, ``params``, ``bench``,
``bag``, ``sweep``, ``ros`` (also ``python -m planner.cli.ros``).

Layer 8 (top): imports anything in ``planner``.
"""
