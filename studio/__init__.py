"""Hybrid Planner Studio: the browser UI (viser) over the headless ``planner`` package.

``studio.app.Studio`` / ``studio.app.serve`` run it; ``studio.cli.register`` adds the
``hybrid-planner studio`` subcommand.
"""
