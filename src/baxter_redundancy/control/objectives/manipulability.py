"""Manipulability (3.5): p = w = sqrt(det(J J^T)), xi its analytic gradient."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.robots.arm import Arm

__all__ = ["Manipulability"]


class Manipulability(Objective):
    """p = w = sqrt(det(J J^T)) (6D), xi from the analytic gradient (3.5)."""

    name = "manipulability"

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(arm.state(q, check_limits=False).w)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return arm.manipulability_gradient(q, check_limits=False)

    def terms(self) -> KernelTerms:
        return KernelTerms(manipulability=1.0)
