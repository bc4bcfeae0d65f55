"""The parts of the studio's ROS mode (:class:`studio.ros_app.RosStudio` puts them together):
:mod:`~studio.ros.graph` (master, parameter server, tf), :mod:`~studio.ros.core` (shared
state), :mod:`~studio.ros.params` (the nodes' parameters), :mod:`~studio.ros.panels` (GUI),
:mod:`~studio.ros.goals` (goals from the scene), :mod:`~studio.ros.view` (render loop),
:mod:`~studio.ros.scene` (scene handles) and :mod:`~studio.ros.status` (status panel)."""
