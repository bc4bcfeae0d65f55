"""The ROS 1 adapters: message conversions, the three nodes, the launch helper and the
bridge the studio uses. Thin: every decision is made by ``planner.navigation``.

Layer 7: may import any core layer; nothing in the core imports it.
"""
