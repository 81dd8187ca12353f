"""The abstract resolver: a task, objectives and limits in, a joint-velocity command out."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.control.limits.limit import Limit
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.tasks.task import Task
from baxter_redundancy.robots.arm import Arm


class Resolver(ABC):
    """Resolves the redundancy of ``arm`` for ``task``, raising ``objective`` within ``limits``.

    Attributes:
        arm, task, objective (or None), limits: what the resolver consumes.
    """

    arm: Arm
    task: Task
    objective: Objective | None
    limits: tuple[Limit, ...]

    @abstractmethod
    def step_into(self, q: NDArray[np.float64], ref: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """One step at q (n,) for the packed reference ref (18,); writes out (n + N_DIAG,)."""

    def solve_into(self, q: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """One step for the task's own reference (:meth:`Task.set_target`)."""
        self.step_into(q, self.task.reference, out)

    def observe(self, t: float, other: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> None:
        """Time t (s) and the other arm's (q, qdot) (or None) before a step: passed to every limit."""
        for lim in self.limits:
            lim.observe(t, other)

    @abstractmethod
    def reset(self, qdot: NDArray[np.float64] | None = None) -> None:
        """Set the previous command (default: at rest)."""
