# Only for catkin workspaces: the package runs without a build (roslaunch on the launch file
# with ROS_PACKAGE_PATH including ros/, as `hybrid-planner ros launch` does).
cmake_minimum_required(VERSION 3.0.2)
project(hybrid_planner_ros)
find_package(catkin REQUIRED)
catkin_package()
catkin_install_python(
  PROGRAMS nodes/astar_global_planner.py nodes/apf_local_planner.py nodes/sim_robot.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
