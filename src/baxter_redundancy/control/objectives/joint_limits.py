"""Joint-limit avoidance (Liegeois): p = -1/(2n) sum_i ((q_i - mid_i) / range_i)^2."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.robots.arm import Arm

__all__ = ["JointLimits"]


class JointLimits(Objective):
    """Joint-limit avoidance: p = -1/(2n) sum_i ((q_i - mid_i) / range_i)^2 (Liegeois)."""

    name = "joint_limits"

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        mid, rng = 0.5 * (arm.lower + arm.upper), arm.upper - arm.lower
        e = (np.asarray(q, dtype=np.float64) - mid) / rng
        return -0.5 * np.sum(e * e, axis=-1) / arm.n

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        mid, rng = 0.5 * (arm.lower + arm.upper), arm.upper - arm.lower
        return -(np.asarray(q, dtype=np.float64) - mid) / (arm.n * rng * rng)

    def terms(self) -> KernelTerms:
        return KernelTerms(limits=1.0)
