"""A robot backend over ROS 1: the real Baxter on its own topics, and a simulated Baxter served as a node.

It imports neither ``control`` nor ``loop`` (the closed loop sits above the backends).
"""
