"""Exact extremes of w within the joint limits, and what is lost at a singularity.

The global search (:mod:`.search`) hands its best grid candidates to
:func:`refine_max` (a bounded L-BFGS-B ascent with the analytic gradient (3.5)) and
:func:`refine_min` (a bounded least-squares solve that drives w to zero); each returns
a :class:`Refinement` with the certificate of how it was found, and
:func:`classify_singularity` names the singularity at a configuration.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.kinematics.manipulability import ball_volume
from baxter_redundancy.robots.arm import Arm

__all__ = ["Extreme", "Refinement", "Singularity", "classify_singularity", "refine_max", "refine_min"]

D6 = ball_volume(6)  # (2 pi)^3 / 48, thesis (2.7)


@dataclass
class Extreme:
    """One configuration of the grid (or of the refinement).

    Attributes:
        w: manipulability. volume: d(6) * w, (2.7). q: (7,) joint values (rad).
        offset: offset number (grid) or None.
    """

    w: float
    q: NDArray[np.float64]
    offset: int | None = None

    @property
    def volume(self) -> float:
        return D6 * self.w

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "w": self.w,
            "volume": self.volume,
            "q": [float(x) for x in self.q],
            "q_deg": [round(math.degrees(float(x)), 6) for x in self.q],
        }
        if self.offset is not None:
            d["offset"] = self.offset
        return d


@dataclass
class Refinement:
    """A refined extreme with its certificate.

    Attributes:
        best: the refined configuration.
        starts: (M, 7) start configurations (the best grid candidates).
        start_w, final_w: (M,) w at each start and after refinement.
        agreement: how many starts reached the best value to ``rtol``.
        rtol: the agreement tolerance.
        method: the optimiser.
        projected_gradient: norm of the projected gradient at the best (rad^-1).
        active: names of joints on a limit at the best.
        iterations: per start.
        extra: method-specific facts (e.g. the singularity).
    """

    best: Extreme
    starts: NDArray[np.float64]
    start_w: NDArray[np.float64]
    final_w: NDArray[np.float64]
    agreement: int
    rtol: float
    method: str
    projected_gradient: float
    active: list[str]
    iterations: list[int]
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        d = self.best.to_json()
        d["certificate"] = {
            "method": self.method,
            "candidates": len(self.starts),
            "starts": [
                {"q": [float(x) for x in s], "w_start": float(a), "w_final": float(b), "iterations": int(it)}
                for s, a, b, it in zip(self.starts, self.start_w, self.final_w, self.iterations, strict=True)
            ],
            "agreement": int(self.agreement),
            "agreement_rtol": self.rtol,
            "projected_gradient_norm": self.projected_gradient,
            "active_limits": self.active,
            "seconds": self.seconds,
        }
        d.update(self.extra)
        return d


@dataclass
class Singularity:
    """What is lost at a (near-)singular configuration.

    Attributes:
        kind: a short name, e.g. ``"wrist"``, ``"elbow"``, ``"shoulder"`` or ``"coupled"``.
        sigma: (6,) singular values.
        lost_direction: (6,) left singular vector of the smallest singular value,
            [v; omega] in the base frame {0}: the task-space direction the tool cannot move in.
        lost_linear, lost_angular: its linear and angular parts' norms (squared sum 1).
        dependent_joints: the smallest sets of joints whose Jacobian columns are
            linearly dependent (names).
        null_motion: (7,) right singular vector of the smallest singular value:
            the joint motion that the singularity adds to the self-motion.
        description: one sentence.
    """

    kind: str
    sigma: NDArray[np.float64]
    lost_direction: NDArray[np.float64]
    lost_linear: float
    lost_angular: float
    dependent_joints: list[list[str]]
    null_motion: NDArray[np.float64]
    description: str

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "description": self.description,
            "singular_values": [float(x) for x in self.sigma],
            "lost_direction": [float(x) for x in self.lost_direction],
            "lost_linear_part": self.lost_linear,
            "lost_angular_part": self.lost_angular,
            "dependent_joints": self.dependent_joints,
            "null_motion": [float(x) for x in self.null_motion],
        }


def _projected_gradient(q: NDArray, g: NDArray, lower: NDArray, upper: NDArray) -> float:
    """Norm of the projected gradient of a function to be minimised (g = its gradient)."""
    return float(np.linalg.norm(np.clip(q - g, lower, upper) - q))


def _active(arm: Arm, q: NDArray, tol: float = 1e-9) -> list[str]:
    return [
        f"{arm.joint_names[j]}={'lower' if abs(q[j] - arm.lower[j]) <= tol else 'upper'}"
        for j in range(7)
        if abs(q[j] - arm.lower[j]) <= tol or abs(q[j] - arm.upper[j]) <= tol
    ]


def _multi_start(
    arm: Arm, starts: NDArray[np.float64], solve: Callable[[NDArray], tuple[NDArray, int]], largest: bool
) -> tuple[list[NDArray], list[float], list[float], list[int]]:
    """Run ``solve(q0) -> (q, iterations)`` from each start, never ending worse than the start.

    Each result is clipped onto the limits; when its w is worse than the start's (lower
    with ``largest``, higher without), the start is kept.

    Returns:
        final configurations, their w, the starts' w and the iteration counts (one per start).
    """
    lo, hi = np.array(arm.lower), np.array(arm.upper)
    finals: list[NDArray] = []
    fw: list[float] = []
    sw: list[float] = []
    its: list[int] = []
    for q0 in np.atleast_2d(starts):
        w0 = float(arm.state(q0).w)
        x, n = solve(q0)
        q = np.clip(x, lo, hi)
        w = float(arm.state(q).w)
        if (w < w0) if largest else (w > w0):  # never worse than the start
            q, w = q0.copy(), w0
        finals.append(q)
        fw.append(w)
        sw.append(w0)
        its.append(n)
    return finals, fw, sw, its


def refine_max(arm: Arm, starts: NDArray[np.float64], rtol: float = 1e-9) -> Refinement:
    """Maximise w within the joint limits from each start (L-BFGS-B, analytic gradient (3.5)).

    Returns the best with its certificate: starts, their final values, the number
    of starts agreeing with the best to ``rtol``, and the projected gradient.
    """
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    lo, hi = np.array(arm.lower), np.array(arm.upper)
    bounds = list(zip(lo, hi, strict=True))

    def f(q: NDArray) -> tuple[float, NDArray]:
        s = arm.state(np.clip(q, lo, hi), gradient=True, check_limits=False)
        assert s.xi is not None
        return -float(s.w), -np.asarray(s.xi)

    def solve(q0: NDArray) -> tuple[NDArray, int]:
        res = minimize(
            f,
            q0,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": 1e-15, "gtol": 1e-11, "maxiter": 1000},
        )
        return res.x, int(res.nit)

    finals, fw, sw, its = _multi_start(arm, starts, solve, largest=True)
    b = int(np.argmax(fw))
    qb = finals[b]
    s = arm.state(qb, gradient=True)
    assert s.xi is not None
    pg = _projected_gradient(qb, -np.asarray(s.xi), lo, hi)
    agree = int(sum(w >= fw[b] * (1 - rtol) for w in fw))
    return Refinement(
        best=Extreme(fw[b], qb),
        starts=np.atleast_2d(starts),
        start_w=np.array(sw),
        final_w=np.array(fw),
        agreement=agree,
        rtol=rtol,
        method="L-BFGS-B (scipy), analytic gradient xi of (3.5), joint-limit bounds",
        projected_gradient=pg,
        active=_active(arm, qb),
        iterations=its,
        seconds=time.perf_counter() - t0,
    )


def refine_min(arm: Arm, starts: NDArray[np.float64], target: float = 1e-13) -> Refinement:
    """Drive w to 0 within the limits from each start: a singular configuration.

    Solves ``J(q)^T u = 0, |u| = 1`` for the joints q (bounded by the limits) and a
    task-space direction u (the direction the singular arm cannot move in) by
    bounded least squares (scipy ``least_squares``, trust-region reflective) with
    the exact Jacobian of the residual, from the analytic Hessian dJ/dq. This is
    smooth even where the two smallest singular values cross (where a Newton
    iteration on sigma_min or on w stalls). u starts as the left singular vector
    of the smallest singular value at the start.
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    lo, hi = np.array(arm.lower), np.array(arm.upper)
    lb = np.concatenate([lo, np.full(6, -np.inf)])
    ub = np.concatenate([hi, np.full(6, np.inf)])

    def fun(x: NDArray) -> NDArray:
        J = arm.jacobian(x[:7], check_limits=False)  # (6, 7)
        u = x[7:]
        return np.concatenate([J.T @ u, [u @ u - 1.0]])

    def jac(x: NDArray) -> NDArray:
        q, u = x[:7], x[7:]
        J = arm.jacobian(q, check_limits=False)
        H = arm.hessian(q, check_limits=False)  # (7, 6, 7): H[i] = dJ/dq_i
        A = np.zeros((8, 13))
        A[:7, :7] = np.einsum("iak,a->ki", H, u)  # d(J^T u)_k / dq_i
        A[:7, 7:] = J.T
        A[7, 7:] = 2.0 * u
        return A

    def solve(q0: NDArray) -> tuple[NDArray, int]:
        U = np.linalg.svd(arm.jacobian(q0))[0]
        x0 = np.concatenate([np.clip(q0, lo, hi), U[:, -1]])
        res = least_squares(
            fun, x0, jac=jac, bounds=(lb, ub), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=100
        )
        return res.x[:7], int(res.nfev)

    finals, fw, sw, its = _multi_start(arm, starts, solve, largest=False)
    b = int(np.argmin(fw))
    qb = finals[b]
    s = arm.state(qb, gradient=True)
    assert s.xi is not None
    sig = float(np.linalg.svd(arm.jacobian(qb), compute_uv=False)[-1])
    return Refinement(
        best=Extreme(fw[b], qb),
        starts=np.atleast_2d(starts),
        start_w=np.array(sw),
        final_w=np.array(fw),
        agreement=int(sum(w < target for w in fw)),
        rtol=target,
        method="bounded least squares on J(q)^T u = 0, |u| = 1 (scipy trf), exact Jacobian from dJ/dq",
        projected_gradient=float(np.linalg.norm(s.xi)),
        active=_active(arm, qb),
        iterations=its,
        seconds=time.perf_counter() - t0,
        extra={"target_w": target, "sigma_min": sig},
    )


def classify_singularity(arm: Arm, q: NDArray[np.float64], rel_tol: float = 1e-6) -> Singularity:
    """Name the singularity at q: which joints' columns are dependent, which direction is lost.

    ``dependent_joints`` are the minimal sets S of joints whose columns J[:, S]
    have sigma_min < rel_tol * sigma_max(J): e.g. two parallel wrist axes through
    one point, or the shoulder-elbow-wrist plane of a stretched arm.
    """
    J = arm.jacobian(q)
    U, s, Vt = np.linalg.svd(J)
    u = U[:, -1]
    u = u * (1.0 if u[np.argmax(np.abs(u))] >= 0 else -1.0)
    lin, ang = float(np.linalg.norm(u[:3])), float(np.linalg.norm(u[3:]))
    tol = rel_tol * s[0]
    # Minimal dependent column sets of at most 5 joints (at a rank-5 singularity every
    # 6 of the 7 columns are dependent, which says nothing).
    minimal: list[tuple[int, ...]] = []
    for r in range(2, 6):
        for S in itertools.combinations(range(7), r):
            if any(set(m) <= set(S) for m in minimal):
                continue
            if np.linalg.svd(J[:, S], compute_uv=False)[-1] < tol:
                minimal.append(S)
    names = [[arm.joint_names[j] for j in S] for S in minimal]
    flat = {j for S in minimal for j in S}
    part = "translation" if lin > 0.9 else "rotation" if ang > 0.9 else "mixed translation/rotation"
    if minimal and flat <= {4, 5, 6}:
        kind = "wrist"
    elif minimal and flat <= {0, 1, 2}:
        kind = "shoulder"
    elif minimal and flat <= {2, 3, 4}:
        kind = "elbow"
    elif minimal:
        kind = "coupled"
    else:
        kind = f"coupled {part}"
    # Stretched arm: the lost linear direction is the shoulder -> tool line.
    F = arm.frames(q)
    p_tool = arm.fk(q)[:3, 3]
    radial = p_tool - F[2, :3, 3]  # from the s1 joint (shoulder)
    reach = float(np.linalg.norm(radial))
    cos_radial = float(abs(radial @ u[:3]) / (reach * lin)) if reach > 0 and lin > 0 else 0.0
    boundary = lin > 0.9 and cos_radial > 0.99
    if boundary and not minimal:
        kind = "boundary (stretched arm)"
    if minimal:
        deps = "; ".join("{" + ", ".join(n) + "}" for n in names)
        jtxt = f"the Jacobian columns of joints {deps} are linearly dependent"
    else:
        jtxt = "no set of 5 or fewer columns is dependent: all seven joints take part (rank 5)"
    d = u[:3] / lin if lin >= ang else u[3:] / ang
    e1, w1 = math.degrees(float(q[3])), math.degrees(float(q[5]))
    description = (
        f"{kind} singularity: {jtxt}; the tool loses a {part} direction "
        f"({'v' if lin >= ang else 'omega'} along [{d[0]:+.3f}, {d[1]:+.3f}, {d[2]:+.3f}] in frame {{0}}, "
        f"linear part {lin:.3f}, angular part {ang:.3f}); elbow {arm.joint_names[3]} = {e1:.2f} deg, "
        f"wrist {arm.joint_names[5]} = {w1:.2f} deg"
    )
    if boundary:
        description += (
            f"; the lost direction is the shoulder-tool line (|cos| = {cos_radial:.4f}, reach {reach:.3f} m "
            "from the s1 joint): the arm is stretched to the boundary of its workspace"
        )
    return Singularity(
        kind=kind,
        sigma=s,
        lost_direction=u,
        lost_linear=lin,
        lost_angular=ang,
        dependent_joints=names,
        null_motion=Vt[5],
        description=description,
    )
