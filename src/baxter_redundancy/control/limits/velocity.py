"""Joint speed caps, thesis Table 1.4: ``|qdot_j| <= qdot_max_j``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.limits.limit import Limit, per_joint
from baxter_redundancy.robots.arm import Arm


class VelocityLimit(Limit):
    """``-vmax <= qdot <= vmax``; the compiled path also caps the null-space motion alone by it.

    Args:
        vmax: the joint speeds (n,) (rad/s), e.g. ``arm.velocity_limits``.
    """

    name = "velocity"

    def __init__(self, vmax: ArrayLike) -> None:
        v = np.asarray(vmax, dtype=np.float64)
        self.vmax = per_joint("speed_limits", v, v.size, allow_inf=False)

    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return -self.vmax, self.vmax.copy()

    def describe(self) -> dict:
        return {"kind": self.name, "vmax": self.vmax.tolist()}
