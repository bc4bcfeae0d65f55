<!--
  Hybrid Planner Studio on ROS 1: A* global planner + APF local planner + simulated robot.

  roslaunch with ROS_PACKAGE_PATH including the repository's ros/ folder (no catkin build
  needed); "hybrid-planner ros launch [SCENARIO] [params FILE]" does that, starts a roscore
  when none runs and passes the arguments below.

  Arguments:
    params            parameter YAML exported by the studio or `hybrid-planner params`
                      (ROS 1 layout {astar_global, inflation_layer, apf_local}), loaded at
                      the launch root so each node finds its private parameters; an optional
                      `simulation:` block (laser, time_limit, seed; written by
                      "hybrid-planner ros launch") is read by sim_robot from /simulation,
                      else sim_robot takes them from the scenario
    scenario          scenario YAML the simulated robot runs (map, start, goal, obstacles)
    python            interpreter for the nodes (empty: the scripts find .venv-ros themselves)
    sim               start the simulated robot (false: bring your own robot, map and TF)
    publish_goal      the simulated robot publishes the scenario's goal on /goal at start
    real_time_factor  simulated seconds per wall second
    rviz              also start RViz with rviz/nav.rviz (Debian's rviz, which setup_ros.sh
                      installs on request); it shows the map, costmap, path, laser, forces, robot and goal,
                      and its "2D Nav Goal" tool (key g) publishes on /move_base_simple/goal
    rviz_display      the X display RViz opens (default $DISPLAY; only the rviz node gets it)
-->
<launch>
  <arg name="params" default="$(dirname)/../config/params.yaml"/>
  <arg name="scenario" default="$(dirname)/../../../maps/scenarios/house.yaml"/>
  <arg name="python" default="$(optenv HYBRID_PLANNER_ROS_PYTHON)"/>
  <arg name="sim" default="true"/>
  <arg name="use_sim_time" default="$(arg sim)"/>
  <arg name="publish_goal" default="true"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="output" default="screen"/>
  <arg name="rviz" default="false"/>
  <arg name="rviz_display" default="$(optenv DISPLAY)"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <rosparam command="load" file="$(arg params)"/>

  <node pkg="hybrid_planner_ros" type="sim_robot.py" name="sim_robot" if="$(arg sim)"
        output="$(arg output)" launch-prefix="$(arg python)" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="publish_goal" value="$(arg publish_goal)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>

  <node pkg="hybrid_planner_ros" type="astar_global_planner.py" name="astar_global"
        output="$(arg output)" launch-prefix="$(arg python)"/>

  <node pkg="hybrid_planner_ros" type="apf_local_planner.py" name="apf_local"
        output="$(arg output)" launch-prefix="$(arg python)"/>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/nav.rviz"
        if="$(arg rviz)" output="log">
    <env name="DISPLAY" value="$(arg rviz_display)"/>
  </node>
</launch>
