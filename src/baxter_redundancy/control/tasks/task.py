"""The abstract task: a tool velocity to realise, with the error feedback (4.3).

A task holds its reference of the current step (:meth:`Task.set_target`, or the packed (18,)
reference of :func:`~baxter_redundancy.control.controller.pack_reference` through
:meth:`Task.set_reference`) and gives, at q, its error ``e = r* - r`` (m,), its Jacobian
(m, n) (``rdot = J qdot``) and the task velocity ``rdot_M = rdot* + H1 e`` of (4.3).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.robots.arm import Arm


class Task(ABC):
    """A primary task of dimension m: reference, error, Jacobian and feedback gains H1.

    Attributes:
        m: the task dimension.
        reference: the packed reference (18,): p* (m), R* (9, row-major), v* (m/s), omega* (rad/s).
    """

    m: int = 0
    name: str = "task"

    def __init__(self) -> None:
        self.reference = np.zeros(18)
        self.reference[3:12] = np.eye(3).reshape(9)

    def set_target(
        self, p: ArrayLike, R: ArrayLike, v: ArrayLike = (0, 0, 0), omega: ArrayLike = (0, 0, 0)
    ) -> None:
        """The reference of this step: p* (3,) (m), R* (3, 3), v* (3,) (m/s), omega* (3,) (rad/s)."""
        parts = [np.asarray(x, dtype=np.float64) for x in (p, R, v, omega)]
        for name, x, shape in zip(("p", "R", "v", "omega"), parts, ((3,), (3, 3), (3,), (3,)), strict=True):
            if x.shape != shape or not np.isfinite(x).all():
                raise InputError(f"set_target: {name} must be finite of shape {shape}, got {x.shape}")
        self.reference[:3], self.reference[3:12] = parts[0], parts[1].reshape(9)
        self.reference[12:15], self.reference[15:18] = parts[2], parts[3]

    def set_reference(self, ref: ArrayLike) -> None:
        """The packed reference (18,) of this step (the layout of ``pack_reference``)."""
        r = np.asarray(ref, dtype=np.float64)
        if r.shape != (18,) or not np.isfinite(r).all():
            raise InputError(f"set_reference takes a finite packed reference (18,), got shape {r.shape}")
        self.reference[:] = r

    @property
    def dimension(self) -> int:
        """m, the number of task coordinates."""
        return int(self.m)

    @property
    @abstractmethod
    def gains(self) -> NDArray[np.float64]:
        """diag(H1) (m,) (1/s) of the error feedback (4.3)."""

    @abstractmethod
    def error(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """e = r* - r (..., m) at q (..., n) (batched)."""

    @abstractmethod
    def jacobian(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """The task Jacobian (..., m, n) at q (..., n): ``rdot = J qdot`` (``de/dq = -J`` where e = 0)."""

    @abstractmethod
    def feedforward(self) -> NDArray[np.float64]:
        """rdot* (m,): the reference velocity."""

    def velocity(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """rdot_M = rdot* + H1 (r* - r) (m,), thesis (4.3)."""
        return self.feedforward() + self.gains * self.error(arm, q)

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {"kind": self.name, "gains": self.gains.tolist()}
