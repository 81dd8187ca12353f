"""Built-in secondary objectives: manipulability (3.5), taught posture (4.1)-(4.2),
joint-limit avoidance, clearance, and weighted sums of them.

One module per family: :mod:`.manipulability` (:class:`Manipulability`), :mod:`.posture`
(:class:`Posture`, the taught posture), :mod:`.joint_limits` (:class:`JointLimits`),
:mod:`.clearance` (:class:`Clearance`, the soft-min of a proximity model's distances) and
:mod:`.weighted_sum` (:class:`WeightedSum`, what ``c * obj + ...`` builds). The abstract
:class:`~baxter_redundancy.control.objective.Objective` is in :mod:`baxter_redundancy.control.objective`.

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control import Manipulability, Posture
    >>> arm = br.baxter.left_arm()
    >>> q = arm.pose("thesis_start")
    >>> obj = Manipulability() + 0.5 * Posture(theta_r=np.zeros(7))
    >>> obj.gradient(arm, q).shape
    (7,)
"""

from baxter_redundancy.control.objectives.clearance import Clearance
from baxter_redundancy.control.objectives.joint_limits import JointLimits
from baxter_redundancy.control.objectives.manipulability import Manipulability
from baxter_redundancy.control.objectives.posture import Posture
from baxter_redundancy.control.objectives.weighted_sum import WeightedSum

__all__ = ["Clearance", "JointLimits", "Manipulability", "Posture", "WeightedSum"]
