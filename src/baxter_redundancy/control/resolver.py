"""Velocity-level redundancy resolution in numpy: thesis (1.36), (3.3), (3.4).

These are the readable reference functions (any task dimension m <= n, batched
where noted). The controller runs the same maths in one compiled step
(:mod:`.resolvers._step`); the tests check the step against a numpy reference of it.

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control import resolve
    >>> arm = br.baxter.left_arm()
    >>> q = arm.pose("thesis_start")
    >>> st = arm.state(q, gradient=True)
    >>> r = resolve(st.J, np.array([0, 0.1, 0, 0, 0, 0]), st.xi, k1=2.0)
    >>> bool(np.allclose(st.J @ r.qdot, [0, 0.1, 0, 0, 0, 0]))
    True
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError

Method = Literal["pinv", "dls"]


class Resolution(NamedTuple):
    """The pieces of one resolved command.

    Attributes:
        qdot: the command (n,) (rad/s), after scaling.
        qdot_task: J+ rdot (n,), before scaling.
        qdot_null: k1 (I - J+ J) xi (n,), before scaling.
        k1: the null-space gain used (after the bound (3.4), if asked).
        scale: the uniform factor in [0, 1] applied to keep speeds (and joints) within limits.
        damping: the damping lambda used (0 for the exact pseudo-inverse).
    """

    qdot: NDArray[np.float64]
    qdot_task: NDArray[np.float64]
    qdot_null: NDArray[np.float64]
    k1: float
    scale: float
    damping: float


def _as_jacobian(J: ArrayLike) -> NDArray[np.float64]:
    A = np.asarray(J, dtype=np.float64)
    if A.ndim < 2 or A.shape[-2] > A.shape[-1] or not np.isfinite(A).all():
        raise InputError(f"Jacobian must be finite, of shape (..., m, n) with m <= n; got {A.shape}")
    return A


def adaptive_damping(sigma_min: ArrayLike, eps: float, lam_max: float) -> NDArray[np.float64]:
    """lambda = lam_max sqrt(1 - (sigma_min / eps)^2) below eps, else 0 (Maciejewski & Klein)."""
    s = np.asarray(sigma_min, dtype=np.float64)
    r = np.clip(s / eps, 0.0, 1.0)
    return lam_max * np.sqrt(1.0 - r * r)


def pseudo_inverse(
    J: ArrayLike,
    method: Literal["svd", "cholesky"] = "svd",
    damping: float = 0.0,
    rcond: float = 1e-10,
) -> NDArray[np.float64]:
    """J+ (..., n, m) of J (..., m, n), thesis (1.36) ``J^T (J J^T)^-1``, computed robustly.

    ``"svd"``: from the SVD, singular values below ``rcond * s_max`` dropped (or damped:
    ``s / (s^2 + damping^2)``). ``"cholesky"``: ``J^T`` times a Cholesky solve of
    ``J J^T + damping^2 I``; it raises :class:`~baxter_redundancy.errors.InputError`
    when that matrix is not positive definite (a singular J without damping).
    No explicit inverse is formed either way.
    """
    A = _as_jacobian(J)
    m = A.shape[-2]
    if method == "svd":
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
        if damping > 0:
            g = s / (s * s + damping * damping)
        else:
            keep = s > rcond * s[..., :1]
            g = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
        return np.swapaxes(Vt, -1, -2) @ (g[..., :, None] * np.swapaxes(U, -1, -2))
    if method == "cholesky":
        G = A @ np.swapaxes(A, -1, -2) + damping * damping * np.eye(m)
        try:
            C = np.linalg.cholesky(G)
        except np.linalg.LinAlgError as exc:
            raise InputError(
                "J J^T is not positive definite (singular J); use damping or method='svd'"
            ) from exc
        # (J J^T)^-1 J = C^-T C^-1 J by two triangular solves.
        Y = np.linalg.solve(C, A)
        X = np.linalg.solve(np.swapaxes(C, -1, -2), Y)
        return np.swapaxes(X, -1, -2)
    raise InputError(f"unknown pseudo-inverse method {method!r}; expected 'svd' or 'cholesky'")


def null_projector(J: ArrayLike, rcond: float = 1e-10) -> NDArray[np.float64]:
    """I - J+ J (..., n, n): orthogonal projector onto the null space of J, from the SVD."""
    A = _as_jacobian(J)
    n = A.shape[-1]
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = (s > rcond * s[..., :1])[..., :, None]
    V = np.where(keep, Vt, 0.0)
    return np.eye(n) - np.swapaxes(V, -1, -2) @ V


def gain_bound(xi: ArrayLike, N: ArrayLike, k3: float, qdot_h: float) -> float:
    """Largest k1 of (3.4): ``[xi^T (I - J+ J) xi]^(-1/2) k3 qdot_H`` (inf when xi^T N xi = 0)."""
    x = np.asarray(xi, dtype=np.float64)
    s = float(x @ np.asarray(N) @ x)
    return float(k3 * qdot_h / np.sqrt(s)) if s > 0 else float("inf")


def uniform_scale(
    qdot: ArrayLike,
    velocity_limits: ArrayLike,
    q: ArrayLike | None = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    dt: float = 0.0,
    margin: float = 0.0,
) -> float:
    """The factor s in [0, 1] with |s qdot_i| <= limit_i and, given q, limits and dt,
    ``lower + margin <= q + s qdot dt <= upper - margin`` for the joints that move outwards.
    """
    v = np.asarray(qdot, dtype=np.float64)
    if not np.isfinite(v).all():
        return 0.0
    lim = np.asarray(velocity_limits, dtype=np.float64)
    a = np.abs(v)
    s = float(min(1.0, np.min(np.where(a > lim, lim / np.where(a > 0, a, 1.0), 1.0))))
    if q is not None and dt > 0:
        qq = np.asarray(q, dtype=np.float64)
        step = s * v * dt
        room = np.where(step > 0, np.asarray(upper) - margin - qq, qq - (np.asarray(lower) + margin))
        room = np.maximum(room, 0.0)
        over = np.abs(step) > room
        if over.any():
            s *= float(np.min(room[over] / np.abs(step[over])))
    return s


def resolve(
    J: ArrayLike,
    rdot: ArrayLike,
    xi: ArrayLike | None = None,
    k1: float = 0.0,
    *,
    method: Method = "pinv",
    lam_max: float = 0.05,
    eps: float = 0.05,
    rcond: float = 1e-10,
    k3: float | None = None,
    qdot_h: float | None = None,
    velocity_limits: ArrayLike | None = None,
    q: ArrayLike | None = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    dt: float = 0.0,
    margin: float = 0.0,
) -> Resolution:
    """qdot = J+ rdot + (I - J+ J) k1 xi, thesis (3.3), then uniform scaling.

    Args:
        J: task Jacobian (m, n).
        rdot: task velocity (m,) (e.g. rdot_M of (4.3)).
        xi: objective gradient (n,) (None: no null-space term).
        k1: null-space gain.
        method: ``"pinv"`` or ``"dls"``: the exact J+ while sigma_min >= eps, below it the
            adaptive damping of :func:`adaptive_damping` (smooth, no switch of branches).
        k3, qdot_h: when both given, k1 is capped by the bound (3.4).
        velocity_limits: when given, the command is scaled uniformly into them.
        q, lower, upper, dt, margin: when given, also no joint leaves its limits within dt.
    """
    A = _as_jacobian(J)
    if A.ndim != 2:
        raise InputError("resolve takes one Jacobian (m, n)")
    m, n = A.shape
    r = np.asarray(rdot, dtype=np.float64)
    if r.shape != (m,):
        raise InputError(f"task velocity must have shape ({m},), got {r.shape}")
    if method not in ("pinv", "dls"):
        raise InputError(f"unknown method {method!r}; expected 'pinv' or 'dls'")
    # both methods degrade smoothly below eps: the damping is 0 at s_min = eps, lam_max at 0
    # ('pinv' is the exact J+ above eps, as 'dls'; the compiled step differs only in speed)
    smin = np.linalg.svd(A, compute_uv=False)[-1]
    lam = float(adaptive_damping(smin, eps, lam_max))
    Jp = pseudo_inverse(A, "svd", damping=lam) if lam > 0 else pseudo_inverse(A, "svd", rcond=rcond)
    task = Jp @ r
    null = np.zeros(n)
    k1_used = float(k1)
    if xi is not None and k1 != 0.0:
        x = np.asarray(xi, dtype=np.float64)
        N = null_projector(A, rcond)
        if k3 is not None and qdot_h is not None:
            k1_used = min(k1_used, gain_bound(x, N, k3, qdot_h))
        null = k1_used * (N @ x)
    qdot = task + null
    s = 1.0
    if velocity_limits is not None:
        s = uniform_scale(qdot, velocity_limits, q, lower, upper, dt, margin)
    return Resolution(qdot * s if np.isfinite(qdot).all() else np.zeros(n), task, null, k1_used, s, lam)
