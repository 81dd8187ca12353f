"""A robot backend: Baxter in the MuJoCo physics engine (issue 11), behind the Robot protocol.

It imports neither ``control`` nor ``loop`` (the closed loop sits above the backends).
"""
