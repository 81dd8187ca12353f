"""A small real proximity model for the control tests: the arm's capsules against spheres.

It has the shape of ``geometry.proximity`` (contract of issue 10: ``Proximity`` fields and
``ProximityModel.compute(q, t, q_other, qdot_other)``), built on the package's compiled
capsule-sphere distances and gradients (``geometry.capsules.sphere_distance_gradient``, tested
against numpy and finite differences in test_geometry.py); the closest points come from
``link_capsules`` + ``segment_point_distance``. Spheres move with constant velocities
(``c(t) = c0 + v t``); ``kind`` marks a sphere as an obstacle (0) or as part of the body (1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.geometry import link_capsules, segment_point_distance, sphere_distance_gradient
from baxter_redundancy.robots.arm import Arm


class Proximity(NamedTuple):
    """The contract's fields (contract10.md), all in {B}."""

    d: NDArray
    grad: NDArray
    ddt: NDArray
    normal: NDArray
    p_link: NDArray
    p_other: NDArray
    link: NDArray
    other: NDArray
    kind: NDArray


class SphereProximity:
    """Capsule-sphere pairs with d < influence.

    Args:
        arm: the arm. centers: (k, 3) sphere centres in {B} at t = 0 (m). radii: (k,) (m).
        velocities: (k, 3) (m/s) or None. kinds: (k,) pair kinds (default 0: obstacles).
        influence: pairs at or beyond this distance are left out (m).
    """

    def __init__(
        self,
        arm: Arm,
        centers: ArrayLike,
        radii: ArrayLike,
        velocities: ArrayLike | None = None,
        kinds: ArrayLike | None = None,
        influence: float = 0.3,
    ) -> None:
        self.arm = arm
        self.c0 = np.atleast_2d(np.asarray(centers, dtype=np.float64))
        k = self.c0.shape[0]
        self.r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (k,)).copy()
        self.v = np.zeros((k, 3)) if velocities is None else np.atleast_2d(np.asarray(velocities, float))
        self.kinds = np.zeros(k, np.int64) if kinds is None else np.asarray(kinds, np.int64)
        self.influence = float(influence)

    def compute(self, q: ArrayLike, t: float = 0.0, q_other=None, qdot_other=None) -> Proximity:
        arm, n = self.arm, self.arm.n
        caps = link_capsules(arm, q, frame="body", check_limits=False)
        rows: list[tuple] = []
        for j in range(self.c0.shape[0]):
            c = self.c0[j] + self.v[j] * t
            d, g = sphere_distance_gradient(arm, q, c, float(self.r[j]), frame="body", check_limits=False)
            dist, _, p = segment_point_distance(caps.a, caps.b, c)  # (K,), (K, 3) closest on the axes
            for link in np.flatnonzero(d < self.influence):
                nrm = (p[link] - c) / dist[link] if dist[link] > 0 else np.array([0.0, 0.0, 1.0])
                rows.append(
                    (
                        d[link],
                        g[link],
                        -float(nrm @ self.v[j]),  # dd/dt of the sphere's own motion
                        nrm,
                        p[link] - caps.radius[link] * nrm,
                        c + self.r[j] * nrm,
                        link,
                        j,
                        self.kinds[j],
                    )
                )
        if not rows:
            z3 = np.zeros((0, 3))
            zi = np.zeros(0, np.int64)
            return Proximity(np.zeros(0), np.zeros((0, n)), np.zeros(0), z3, z3, z3, zi, zi, zi)
        cols = list(zip(*rows, strict=True))
        return Proximity(
            np.array(cols[0]),
            np.array(cols[1]).reshape(-1, n),
            np.array(cols[2]),
            np.array(cols[3]),
            np.array(cols[4]),
            np.array(cols[5]),
            np.array(cols[6], np.int64),
            np.array(cols[7], np.int64),
            np.array(cols[8], np.int64),
        )
