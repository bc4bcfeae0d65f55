"""rosbag recording (ROS 1, ROS 2 mcap or sqlite3) and the analysis of any bag.

Layer 6: imports ``sim`` and below.
"""
