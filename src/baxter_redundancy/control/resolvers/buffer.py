"""The command buffer: the joint-velocity command and the step's diagnostics in one array.

A step writes ``out`` (n + N_DIAG,): ``out[:n]`` the command qdot (rad/s), then one float per
diagnostic at ``out[n + slot]`` with the slots below (public, stable: the closed loop reads them).
:class:`CommandBuffer` holds such an array with named views, so reading a diagnostic costs one
index (zero-cost against the private constants it replaces).

Example:
    >>> import numpy as np
    >>> buf = CommandBuffer(7)
    >>> buf.array[7 + SCALE] = 0.5
    >>> buf.scale, buf.qdot.shape, buf.diagnostics.shape
    (0.5, (7,), (13,))
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

W = 0  # manipulability w (6D) at q
P = 1  # objective value p(q)
K1 = 2  # k1 used (after the bound (3.4) and the saturation)
SCALE = 3  # task scale s in [0, 1]: J qdot = s rdot (1: the task velocity is realised)
EP = 4  # |position error| (m)
EO = 5  # |orientation error| (rad)
LAM = 6  # damping lambda used
SING = 7  # 1.0 if the SVD (near-singular or DLS) branch ran
CLAMPED = 8  # number of joints clamped at a bound of their box (saturation in the null space)
FALLBACK = 9  # 1.0 if the task direction could not be kept (infeasible within the joint boxes)
ACCEL = 10  # 1.0 if the acceleration bound limited a joint (the command lags the resolved one)
SOLVER = 11  # 0 solved (closed forms: always), 1 QP infeasible -> fallback, 2 QP solver failure -> fallback
CLEARANCE = 12  # min signed distance d (m) of the pairs the limits saw this step, inf if none
N_DIAG = 13


class Slot(IntEnum):
    """The diagnostic slots after the n joint velocities (the module constants, as an enum)."""

    W = W
    P = P
    K1 = K1
    SCALE = SCALE
    EP = EP
    EO = EO
    LAM = LAM
    SING = SING
    CLAMPED = CLAMPED
    FALLBACK = FALLBACK
    ACCEL = ACCEL
    SOLVER = SOLVER
    CLEARANCE = CLEARANCE


class CommandBuffer:
    """One (n + N_DIAG,) float array with named views: pass ``array`` to ``step_into``.

    Args:
        n: the number of joints.

    Attributes:
        array: the whole buffer (n + N_DIAG,). qdot: view of the command (n,) (rad/s).
        diagnostics: view of the diagnostics (N_DIAG,), indexed by the slot constants.
    """

    __slots__ = ("array", "diagnostics", "n", "qdot")

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.array: NDArray[np.float64] = np.zeros(self.n + N_DIAG)
        self.qdot = self.array[: self.n]
        self.diagnostics = self.array[self.n :]

    @property
    def w(self) -> float:
        """Manipulability at q."""
        return float(self.diagnostics[W])

    @property
    def objective(self) -> float:
        """p(q)."""
        return float(self.diagnostics[P])

    @property
    def k1(self) -> float:
        """The null-space gain used."""
        return float(self.diagnostics[K1])

    @property
    def scale(self) -> float:
        """Task scale s in [0, 1]."""
        return float(self.diagnostics[SCALE])

    @property
    def position_error(self) -> float:
        """|p* - p| (m)."""
        return float(self.diagnostics[EP])

    @property
    def orientation_error(self) -> float:
        """|log(R* R^T)| (rad)."""
        return float(self.diagnostics[EO])

    @property
    def damping(self) -> float:
        """Damping lambda used."""
        return float(self.diagnostics[LAM])

    @property
    def svd_branch(self) -> bool:
        """True if the SVD branch ran."""
        return bool(self.diagnostics[SING])

    @property
    def clamped(self) -> int:
        """Joints clamped at a bound."""
        return int(self.diagnostics[CLAMPED])

    @property
    def fallback(self) -> bool:
        """True if the task direction could not be kept."""
        return bool(self.diagnostics[FALLBACK])

    @property
    def accel_limited(self) -> bool:
        """True if the acceleration bound limited a joint."""
        return bool(self.diagnostics[ACCEL])

    @property
    def solver(self) -> int:
        """0 solved, 1 infeasible (fallback), 2 solver failure (fallback)."""
        return int(self.diagnostics[SOLVER])

    @property
    def clearance(self) -> float:
        """The smallest signed distance (m) the limits saw (inf: no pair)."""
        return float(self.diagnostics[CLEARANCE])
