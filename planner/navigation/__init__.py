"""The navigation core that the simulator and the ROS nodes both run.

Nav2's split in two halves, so that the ROS graph (``astar_global`` + ``apf_local``) and the
simulator (both halves in one loop) make the same decisions from the same parameters:

* :class:`~planner.navigation.global_navigator.GlobalNavigator`: costmap, planner, replan
  policy (fix 5), planning on the observed map, traps marked where the robot got stuck;
* :class:`~planner.navigation.local_navigator.LocalNavigator`: the APF controller, the goal
  and progress checkers, stuck detection and escapes (fix 1);
* shared pieces: :mod:`~planner.navigation.setup` (params -> costmap, planner options,
  robot limits), :mod:`~planner.navigation.replan`, :mod:`~planner.navigation.observed`,
  :mod:`~planner.navigation.clearance`, :mod:`~planner.navigation.events`.

Layer 4: imports ``planning``, ``control`` and below.
"""
