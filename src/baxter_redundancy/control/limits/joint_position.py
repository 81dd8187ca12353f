"""Joint limits with the braking-aware look-ahead of the simulator's rule.

A joint moving towards a limit must be able to stop before it with the deceleration ``a``:
``v dt + v^2 / (2 a) <= room`` with ``room = upper - margin - q`` (or ``q - lower - margin``),
so ``v <= 2 room / (dt + sqrt(dt^2 + 2 room / a))`` (``a = inf``: ``room / dt``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.limits.limit import Limit, per_joint
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.arm import Arm


def braking_speed(room: NDArray[np.float64], dt: float, a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The largest v >= 0 (n,) with ``v dt + v^2 / (2 a) <= room`` (0 where room <= 0)."""
    r = np.maximum(room, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        v = 2.0 * r / (dt + np.sqrt(dt * dt + 2.0 * r / a))
    return np.where(room > 0.0, np.where(np.isinf(room), np.inf, v), 0.0)


class JointPositionLimit(Limit):
    """``lower + margin <= q + qdot dt`` (and the upper side), with braking at ``deceleration``.

    Args:
        lower, upper: joint limits (n,) (rad).
        margin: commands keep joints this far inside (rad).
        deceleration: the braking deceleration (n,) (rad/s^2), ``inf``: look one period ahead only.
    """

    name = "joint_position"

    def __init__(
        self, lower: ArrayLike, upper: ArrayLike, margin: float = 1e-6, deceleration: ArrayLike = np.inf
    ) -> None:
        lo, up = np.asarray(lower, dtype=np.float64).copy(), np.asarray(upper, dtype=np.float64).copy()
        if lo.shape != up.shape or lo.ndim != 1 or not np.all(lo < up):
            raise ConfigError(f"joint limits must be (n,) with lower < upper, got {lower!r}, {upper!r}")
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ConfigError(f"margin = {margin!r} is out of range ([0.0, inf])")
        self.lower, self.upper, self.margin = lo, up, float(margin)
        self.deceleration = per_joint("deceleration", deceleration, lo.size)

    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        qq = np.asarray(q, dtype=np.float64)
        hi = braking_speed(self.upper - self.margin - qq, dt, self.deceleration)
        lo = -braking_speed(qq - (self.lower + self.margin), dt, self.deceleration)
        return lo, hi

    def describe(self) -> dict:
        return {"kind": self.name, "margin": self.margin, "deceleration": self.deceleration.tolist()}
