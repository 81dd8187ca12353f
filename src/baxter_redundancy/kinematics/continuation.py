"""The self-motion walker: predictor-corrector continuation along the postures of one tool pose.

At a tool pose ``T`` where the Jacobian J (6, 7) has full rank, the configurations with
``fk(q) = T`` form a one-dimensional curve. :func:`walk_self_motion` follows it one way:

* predictor: a step of length ``h`` (rad, joint-space arc length) along the null direction
  ``n(q)`` of J, its sign kept continuous (``n_k . n_{k-1} > 0``);
* corrector: Gauss-Newton re-projection onto ``T`` with minimum-norm steps ``dq = J^+ e``
  (orthogonal to the null space) to ``tol`` (m and rad);
* step control: ``h`` halves when the corrector fails, the tangent turns by more than 30 degrees,
  or the predictor leaves the joint limits; it stops at a limit once ``h`` falls below ``min_step``.

It is the one walker of the package: :func:`~baxter_redundancy.analysis.selfmotion.trace_self_motion`
traces whole curves with it (both ways, until the curve closes or meets a limit), and
:func:`~baxter_redundancy.geometry.teach.teach_posture` sweeps the self-motion with it until a
posture clears the obstacle (``stop``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.kinematics import _ik_kernels as _K
from baxter_redundancy.kinematics.chain import Chain, JacobianFrame
from baxter_redundancy.kinematics.manipulability import null_direction

__all__ = ["Arm", "limit_name", "project", "walk_self_motion", "wrap_angles"]


class Arm(Protocol):
    """What the walker needs of an arm (:class:`baxter_redundancy.robots.Arm` has it): kinematics
    sits below ``robots/`` and does not import it."""

    @property
    def chain(self) -> Chain: ...

    @property
    def lower(self) -> NDArray[np.float64]: ...

    @property
    def upper(self) -> NDArray[np.float64]: ...

    @property
    def joint_names(self) -> Sequence[str]: ...

    def jacobian(
        self, q: ArrayLike, frame: JacobianFrame = "base", axes: Any = "all", check_limits: bool = True
    ) -> NDArray[np.float64]: ...


def project(arm: Arm, T: NDArray[np.float64], q: NDArray[np.float64], tol: float, max_iter: int) -> bool:
    """Re-project q (n,) (rad, float64, changed in place) onto the pose T (4, 4) in {0}.

    Minimum-norm Gauss-Newton steps (compiled ``newton_project``). Returns True when the position
    (m) and orientation (rad) errors end within ``tol``; joint limits are not checked.
    """
    c = arm.chain
    dp, th, _ = _K.newton_project(T, q, c.table, c.T_flange_tool, c.lower, c.upper, tol, max_iter, False)
    return bool(dp <= tol and th <= tol)


def wrap_angles(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle differences (rad) wrapped into [-pi, pi) (revolute joints: q and q + 2 pi are one posture)."""
    return (d + np.pi) % (2.0 * np.pi) - np.pi


def limit_name(
    arm: Arm, q: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> str:
    """``"limit <joint> (lower|upper)"``: the limit (rad, (n,) each) nearest to q (n,) (rad)."""
    lo = q - lower
    hi = upper - q
    j = int(np.argmin(np.minimum(lo, hi)))
    return f"limit {arm.joint_names[j]} ({'lower' if lo[j] <= hi[j] else 'upper'})"


def walk_self_motion(
    arm: Arm,
    T: NDArray[np.float64],
    q0: NDArray[np.float64],
    t0: NDArray[np.float64],
    step: float,
    min_step: float,
    max_steps: int,
    tol: float,
    close_check: bool,
    lower: NDArray[np.float64] | None = None,
    upper: NDArray[np.float64] | None = None,
    stop: Callable[[NDArray[np.float64]], bool] | None = None,
) -> tuple[list[NDArray[np.float64]], str]:
    """Walk the self-motion of the pose T from q0 along +t0 (module doc).

    Args:
        arm: the arm (7 joints).
        T: the tool pose held (4, 4) in {0}, C-contiguous.
        q0: the start (n,) (rad), on the pose. t0: the null direction (n,) to leave it by (unit).
        step: largest predictor step (rad, joint-space arc length). min_step: smallest step (rad)
            before stopping at a limit.
        max_steps: most postures to return. tol: corrector tolerance (m and rad).
        close_check: stop with ``"closed"`` when the walk comes back within 1.5 steps of q0
            (angles modulo 2 pi).
        lower, upper: the joint limits (n,) (rad) to stay within; default the arm's.
        stop: called with each new posture; True ends the walk with ``"stop"`` (that posture kept).

    Returns:
        (the new postures, each (n,) (rad), in order; why the walk ended: ``"closed"``, ``"stop"``,
        ``"limit <joint> (lower|upper)"``, ``"stalled"`` or ``"max_steps"``).
    """
    lower = arm.lower if lower is None else lower
    upper = arm.upper if upper is None else upper
    q, t = q0.copy(), t0.copy()
    out: list[NDArray[np.float64]] = []
    h = step
    travelled = 0.0
    cos_max_turn = np.cos(np.radians(30.0))
    while len(out) < max_steps:
        qp = q + h * t
        if np.any(qp < lower) or np.any(qp > upper):
            if h <= min_step:
                return out, limit_name(arm, q, lower, upper)
            h *= 0.5
            continue
        qc = qp.copy()
        ok = project(arm, T, qc, tol, 8)
        inside = not (np.any(qc < lower) or np.any(qc > upper))
        jump = np.linalg.norm(qc - q)
        if ok and inside and jump < 2.0 * h:
            tn, _ = null_direction(arm.jacobian(qc, check_limits=False))
            if tn @ t < 0.0:
                tn = -tn
            if tn @ t >= cos_max_turn or h <= min_step:
                q, t = qc, tn
                out.append(q)
                travelled += jump
                h = min(1.5 * h, step)
                if stop is not None and stop(q):
                    return out, "stop"
                if (
                    close_check
                    and travelled > 4.0 * step
                    and np.linalg.norm(wrap_angles(q - q0)) < 1.5 * step
                ):
                    return out, "closed"
                continue
        if h <= min_step:
            return out, (limit_name(arm, q, lower, upper) if ok and not inside else "stalled")
        h *= 0.5
    return out, "max_steps"
