"""Hybrid Planner Studio's headless core, importable without viser or any UI package.

Layered subpackages, lowest first; a module imports only from lower layers (and its own
package), which ``tests/planner/test_layer_rule.py`` checks on the source:

0. ``errors``, ``fileio``, ``types``: named exceptions, atomic writes, poses/twists/scans
1. ``config``: the parameter tree, its names and YAML layouts
2. ``world``: grid, distance transform, costmaps, obstacles, map files, generated maps
3. ``planning`` (global planner, grid search kernel) and ``control`` (APF, controller,
   checkers, kinematic limits), independent of each other
4. ``navigation``: the one navigation core the simulator and the ROS nodes both run
5. ``sim``: simulated laser and robot, simulator, runner thread, scenarios, metrics
6. ``tuning`` (sweeps), ``bag`` (record, analyse), ``bench`` (benchmarks)
7. ``ros1``: the ROS 1 adapters (nothing below imports them)
8. ``cli``: the ``hybrid-planner`` command
"""

__version__ = "0.1.0"
