"""Built-in secondary objectives: manipulability (3.5), taught posture (4.1)-(4.2),
joint-limit avoidance, and weighted sums of them.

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

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots.arm import Arm

__all__ = ["JointLimits", "Manipulability", "Posture", "WeightedSum"]


class Manipulability(Objective):
    """p = w = sqrt(det(J J^T)) (6D), xi from the analytic gradient (3.5)."""

    name = "manipulability"

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(arm.state(q, check_limits=False).w)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return arm.manipulability_gradient(q, check_limits=False)

    def terms(self) -> KernelTerms:
        return KernelTerms(manipulability=1.0)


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


class WeightedSum(Objective):
    """p = sum_i c_i p_i of other objectives.

    At most one :class:`Posture` can be compiled; custom objectives are evaluated in
    Python and passed to the compiled step as an extra gradient.
    """

    name = "weighted_sum"

    def __init__(self, parts: Sequence[tuple[float, Objective]]) -> None:
        flat: list[tuple[float, Objective]] = []
        for part in parts:
            if not isinstance(part, tuple | list) or len(part) != 2:
                raise InputError(f"weighted sum parts must be (weight, Objective) pairs, got {part!r}")
            c, obj = part
            if not isinstance(obj, Objective):
                raise InputError(f"weighted sum parts must be Objectives, got {obj!r}")
            if (
                isinstance(c, bool)
                or not isinstance(c, int | float | np.integer | np.floating)
                or not np.isfinite(c)
            ):
                raise InputError(f"objective weight must be a finite number, got {c!r}")
            if isinstance(obj, WeightedSum):
                flat.extend((c * c2, o2) for c2, o2 in obj.parts)
            else:
                flat.append((float(c), obj))
        self.parts = flat

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return sum(c * o.value(arm, q) for c, o in self.parts)  # type: ignore[return-value]

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return sum(c * o.gradient(arm, q) for c, o in self.parts)  # type: ignore[return-value]

    def python_parts(self) -> list[tuple[float, Objective]]:
        """The parts the compiled step cannot evaluate (custom or a second posture)."""
        return self._split()[1]

    def _split(self) -> tuple[KernelTerms, list[tuple[float, Objective]]]:
        manip = post = lim = 0.0
        theta_r = h2 = None
        rest: list[tuple[float, Objective]] = []
        for c, o in self.parts:
            t = o.terms()
            if t.extra:
                rest.append((c, o))
            elif t.posture:
                if theta_r is None:
                    post, theta_r, h2 = c, t.theta_r, t.h2
                else:
                    rest.append((c, o))
            else:
                manip += c * t.manipulability
                lim += c * t.limits
        return KernelTerms(manip, post, lim, 1.0 if rest else 0.0, theta_r, h2), rest

    def terms(self) -> KernelTerms:
        return self._split()[0]

    def describe(self) -> dict:
        return {"kind": self.name, "parts": [{"weight": c, **o.describe()} for c, o in self.parts]}
