"""Limits: bounds on the joint velocities at the current state.

One module per family: :mod:`.limit` (the abstract :class:`Limit`), :mod:`.velocity`
(:class:`VelocityLimit`, the speed caps of Table 1.4), :mod:`.acceleration`
(:class:`AccelerationLimit`, the change of the command per step), :mod:`.joint_position`
(:class:`JointPositionLimit`, the joint limits with the braking-aware look-ahead). The dampers of
:mod:`.dampers` (NEO's velocity dampers: :class:`JointDamper`, a box; :class:`ObstacleDamper` and
:class:`SelfCollisionDamper` on a proximity model, inequality rows ``-g qdot <= ...`` only, which the
closed form refuses: ``is_box = False``).
"""

from baxter_redundancy.control.limits.acceleration import AccelerationLimit
from baxter_redundancy.control.limits.dampers import (
    CollisionDamper,
    JointDamper,
    ObstacleDamper,
    PredictiveObstacleDamper,
    SelfCollisionDamper,
)
from baxter_redundancy.control.limits.joint_position import JointPositionLimit
from baxter_redundancy.control.limits.limit import Limit
from baxter_redundancy.control.limits.velocity import VelocityLimit

__all__ = [
    "AccelerationLimit",
    "CollisionDamper",
    "JointDamper",
    "JointPositionLimit",
    "Limit",
    "ObstacleDamper",
    "PredictiveObstacleDamper",
    "SelfCollisionDamper",
    "VelocityLimit",
]
