"""The taught posture (4.1)-(4.2): p = -1/2 (q - theta_r)^T H2 (q - theta_r)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots.arm import Arm

__all__ = ["Posture"]


class Posture(Objective):
    """Taught posture: p = -1/2 (q - theta_r)^T H2 (q - theta_r), xi = -H2 (q - theta_r).

    Thesis (4.1)-(4.2). The thesis writes p without the minus sign yet asks it to be
    "as large as possible" and uses xi = -H2 (q - theta_r): with the sign here, p is
    maximised at theta_r and k1 > 0 pulls the arm towards the taught posture.

    Args:
        theta_r: the taught posture (n,) (rad).
        h2: diag(H2) (n,) or a scalar, > 0.
    """

    name = "posture"

    def __init__(self, theta_r: ArrayLike, h2: ArrayLike = 1.0) -> None:
        th = as_real(theta_r, "theta_r")
        if th.ndim != 1 or not np.isfinite(th).all():
            raise InputError(f"theta_r must be a finite vector of joint angles, got {theta_r!r}")
        h = as_real(h2, "h2")
        if h.shape not in ((), th.shape):
            raise InputError(f"h2 must be a number or {th.shape[0]} numbers, got shape {h.shape}")
        h = np.broadcast_to(h, th.shape).copy()
        if not (np.all(h > 0) and np.isfinite(h).all()):
            raise InputError(f"H2 diagonal entries must be > 0, got {h2!r}")
        self.theta_r = th
        self.h2 = h

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        e = np.asarray(q, dtype=np.float64) - self.theta_r
        return -0.5 * np.sum(self.h2 * e * e, axis=-1)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return -self.h2 * (np.asarray(q, dtype=np.float64) - self.theta_r)

    def terms(self) -> KernelTerms:
        return KernelTerms(posture=1.0, theta_r=self.theta_r, h2=self.h2)

    def describe(self) -> dict:
        return {"kind": self.name, "theta_r": self.theta_r.tolist(), "h2": self.h2.tolist()}
