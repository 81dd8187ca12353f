"""Limits: bounds on the joint velocities at the current state.

One module per family: :mod:`.limit` (the abstract :class:`Limit`), :mod:`.velocity`
(:class:`VelocityLimit`, the speed caps of Table 1.4), :mod:`.acceleration`
(:class:`AccelerationLimit`, the change of the command per step), :mod:`.joint_position`
(:class:`JointPositionLimit`, the joint limits with the braking-aware look-ahead). The dampers of
the next issue (obstacles, self-collision: ``d_dot >= -xi (d - d_s) / (d_i - d_s)``) are Limits too:
they give only :meth:`Limit.inequalities` rows ``-n^T J_p qdot <= ...`` and a box where one is
meaningful, in a module ``dampers.py`` here.
"""

from baxter_redundancy.control.limits.acceleration import AccelerationLimit
from baxter_redundancy.control.limits.joint_position import JointPositionLimit
from baxter_redundancy.control.limits.limit import Limit
from baxter_redundancy.control.limits.velocity import VelocityLimit

__all__ = ["AccelerationLimit", "JointPositionLimit", "Limit", "VelocityLimit"]
