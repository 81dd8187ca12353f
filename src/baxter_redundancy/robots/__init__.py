"""Robot models: the Baxter facts and the :class:`Arm` type."""

from baxter_redundancy.robots.arm import Arm, KinematicState

__all__ = ["Arm", "KinematicState"]
