"""The abstract secondary objective p(q) of the null-space term, thesis (3.1)-(3.3).

Every objective is *maximised*: the null-space velocity is ``k1 (I - J+ J) xi`` with
``xi = dp/dq``, so ``k1 > 0`` climbs p. Objectives are batched over configurations
``q`` of shape (..., n) and evaluated with numpy; the built-in ones also map onto
the compiled control step through :meth:`Objective.terms`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.robots.arm import Arm


class KernelTerms(NamedTuple):
    """Weights of the built-in objectives in the compiled control step.

    ``extra`` is the weight of a gradient computed in Python (a custom objective);
    ``theta_r`` and ``h2`` are the taught posture and diag(H2) of (4.1) (or None).
    """

    manipulability: float = 0.0
    posture: float = 0.0
    limits: float = 0.0
    extra: float = 0.0
    theta_r: NDArray[np.float64] | None = None
    h2: NDArray[np.float64] | None = None


class Objective(ABC):
    """A scalar performance criterion p(q) to maximise in the null space."""

    name: str = "objective"

    @abstractmethod
    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """p(q) for configurations (..., n); shape (...)."""

    @abstractmethod
    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """xi = dp/dq, shape (..., n)."""

    def terms(self) -> KernelTerms:
        """How the compiled step evaluates this objective (default: in Python, weight 1)."""
        return KernelTerms(extra=1.0)

    def __mul__(self, weight: float) -> Objective:
        from baxter_redundancy.control.objectives import WeightedSum

        return WeightedSum([(float(weight), self)])

    __rmul__ = __mul__

    def __add__(self, other: Objective) -> Objective:
        from baxter_redundancy.control.objectives import WeightedSum

        return WeightedSum([(1.0, self), (1.0, other)])

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {"kind": self.name}
