"""Robot models: the Baxter facts, the :class:`Arm` type and the :class:`Robot` protocol."""

from baxter_redundancy.robots.arm import Arm, KinematicState
from baxter_redundancy.robots.robot import Event, JointState, Robot

__all__ = ["Arm", "Event", "JointState", "KinematicState", "Robot"]
