"""A robot backend: the kinematic simulated Baxter (it implements :class:`~baxter_redundancy.robots.Robot`).

The closed loop that drives it lives in :mod:`baxter_redundancy.loop`; this package imports
neither ``control`` nor ``loop``.
"""

from baxter_redundancy.sim.baxter import COMMAND_TIMEOUT, SimulatedBaxter

__all__ = ["COMMAND_TIMEOUT", "SimulatedBaxter"]
