"""The bound on the change of the command per step: ``|qdot - qdot_prev| <= a_max dt``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.limits.limit import Limit, per_joint
from baxter_redundancy.robots.arm import Arm


class AccelerationLimit(Limit):
    """``qdot_prev - a_max dt <= qdot <= qdot_prev + a_max dt``.

    Args:
        amax: a_max (n,) (rad/s^2); ``inf`` switches a joint's bound off.
    """

    name = "acceleration"

    def __init__(self, amax: ArrayLike) -> None:
        a = np.asarray(amax, dtype=np.float64)
        self.amax = per_joint("max_acceleration", a, a.size)

    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        da = self.amax * dt
        return qdot_prev - da, qdot_prev + da

    def describe(self) -> dict:
        return {"kind": self.name, "amax": self.amax.tolist()}
