"""What the robot's world is made of: the grid helper, distance transforms, costmaps,
obstacles (static and moving), map files (ROS map_server, Moving AI, images) and generated maps.

Layer 2: imports the shared vocabulary and ``planner.config`` only.
"""
