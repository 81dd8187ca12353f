"""Weighted sums p = sum_i c_i p_i of objectives (``c * obj + ...`` builds one)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.errors import InputError
from baxter_redundancy.robots.arm import Arm

__all__ = ["WeightedSum"]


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
        # A sum watches the time when a part does (Clearance of a moving obstacle, a planned
        # posture): then, and only then, it has ``observe`` (Controller.needs_time asks for it).
        if any(hasattr(o, "observe") for _, o in flat):
            self.observe = self._observe_parts

    def _observe_parts(self, t: float, other: Any = None) -> None:
        """Forward the time (s) and the other arm's (q, qdot) to every part that watches them."""
        for _, o in self.parts:
            obs = getattr(o, "observe", None)
            if obs is not None:
                obs(t, other)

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
