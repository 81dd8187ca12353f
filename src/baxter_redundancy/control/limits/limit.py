"""The abstract limit: a bound on the joint velocities for the next control period.

A limit gives, at the state (q, the previous command, the period dt), both

* a box ``lo <= qdot <= hi`` (n,) per joint, which the closed-form resolver enforces by
  uniform scaling and saturation in the null space (:meth:`Limit.box`, :meth:`Limit.scale`);
* linear inequalities ``G qdot <= h`` (k, n), (k,) for a QP (:meth:`Limit.inequalities`;
  by default the box's rows ``qdot_j <= hi_j`` and ``-qdot_j <= -lo_j``, infinite bounds left out).

A user limit implements :meth:`Limit.box` (and :meth:`Limit.inequalities` if it is not a box) in
Python; the closed-form resolver then evaluates it each step and intersects its box with the
compiled ones (the slower Python path, see :class:`~baxter_redundancy.control.resolvers.ClosedFormResolver`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.arm import Arm


def per_joint(name: str, value: ArrayLike, n: int, allow_inf: bool = True) -> NDArray[np.float64]:
    """One positive number or n of them, as an (n,) array; ConfigError names ``name``."""
    try:
        a = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)).copy()
    except (ValueError, TypeError):
        raise ConfigError(f"{name} must be one number or {n} numbers, got {value!r}") from None
    if np.isnan(a).any() or not np.all(a > 0) or (not allow_inf and not np.isfinite(a).all()):
        raise ConfigError(f"{name} must be > 0{' (inf: off)' if allow_inf else ' and finite'}, got {value!r}")
    return a


class Limit(ABC):
    """A bound on qdot (n,) at the current state."""

    name: str = "limit"
    is_box: bool = True  # False: inequalities beyond the box (the closed form refuses such a limit)

    def observe(self, t: float, other: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        """The time t (s) and the other arm's (q (n,), qdot (n,)) before a step (default: ignored).

        The closed loop calls it once per step through ``Controller.observe`` and
        ``Resolver.observe``; limits on moving things (obstacles, the other arm) read it.
        """
        return None

    @abstractmethod
    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The admissible box (lo (n,), hi (n,)) in rad/s; +-inf where the limit does not bound."""

    def inequalities(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``G qdot <= h``: G (k, n), h (k,); the box's finite rows by default."""
        lo, hi = self.box(arm, q, qdot_prev, dt)
        n = lo.shape[0]
        eye = np.eye(n)
        G = np.concatenate([eye[np.isfinite(hi)], -eye[np.isfinite(lo)]])
        h = np.concatenate([hi[np.isfinite(hi)], -lo[np.isfinite(lo)]])
        return G, h

    def scale(
        self,
        arm: Arm,
        q: NDArray[np.float64],
        qdot_prev: NDArray[np.float64],
        dt: float,
        qdot: ArrayLike,
    ) -> float:
        """The largest s in [0, 1] with ``s qdot`` in the box (0 if the box excludes 0 too)."""
        lo, hi = self.box(arm, q, qdot_prev, dt)
        v = np.asarray(qdot, dtype=np.float64)
        if not (np.all(lo <= 0.0) and np.all(hi >= 0.0)):
            return 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(v > 0, hi / v, np.where(v < 0, lo / v, np.inf))
        return float(min(1.0, np.min(up)))

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {"kind": self.name}
