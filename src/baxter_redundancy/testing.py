"""A test harness for derivatives and for the contract of objectives, tasks and limits.

Finite differences that get the step right (:func:`numjac`, :func:`numhess`,
:func:`numjac_pose`), configuration samplers (:func:`sample_configurations`,
:func:`singular_configurations`) and the contract checks any secondary objective,
task or joint-velocity limit must pass (:func:`check_objective`, :func:`check_task`,
:func:`check_limit`). The checks raise :class:`ContractError` (an ``AssertionError``
and a :class:`~baxter_redundancy.BaxterRedundancyError`) naming what failed, and
return a small report of the errors they measured. No pytest needed.

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.testing import check_objective, numjac
    >>> numjac(lambda x: np.sin(x).sum(-1), np.zeros(3)).round(9)
    array([1., 1., 1.])
    >>> class Stretch:  # a user's objective: p = -|q|^2 / 2
    ...     def value(self, arm, q):
    ...         return -0.5 * np.sum(np.square(q), axis=-1)
    ...     def gradient(self, arm, q):
    ...         return -np.asarray(q, dtype=float)
    >>> report = check_objective(Stretch(), br.baxter.left_arm())
    >>> report.max_gradient_error < 1e-8
    True
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy import Arm, BaxterRedundancyError, min_singular_value

__all__ = [
    "ContractError",
    "LimitReport",
    "ObjectiveReport",
    "TaskReport",
    "check_limit",
    "check_objective",
    "check_task",
    "numhess",
    "numjac",
    "numjac_pose",
    "sample_configurations",
    "singular_configurations",
]

Method = Literal["forward", "central", "richardson"]

# Default relative steps: they balance truncation and rounding error for each stencil
# (eps_mach^(1/2), ^(1/3), ^(1/5)); the absolute step is eps * max(1, |x_i|).
_EPS_MACH = float(np.finfo(np.float64).eps)
DEFAULT_EPS: dict[str, float] = {
    "forward": _EPS_MACH ** (1 / 2),
    "central": _EPS_MACH ** (1 / 3),
    "richardson": _EPS_MACH ** (1 / 5),
}


class ContractError(BaxterRedundancyError, AssertionError):
    """An objective, task, limit or derivative fails the contract it claims to meet."""


class ObjectiveReport(NamedTuple):
    """What :func:`check_objective` measured.

    Attributes:
        configurations: number of random configurations compared with finite differences.
        max_gradient_error: max |xi - numjac(p)| over them and the joints.
        max_gradient: max |xi| there (a comparison of zeros proves little).
        max_batch_mismatch: max difference between batched and one-at-a-time results.
        special_configurations: number of singular / at-limit configurations checked finite.
    """

    configurations: int
    max_gradient_error: float
    max_gradient: float
    max_batch_mismatch: float
    special_configurations: int


class TaskReport(NamedTuple):
    """What :func:`check_task` measured (``max_jacobian_error``: max |J - numjac(e)|)."""

    configurations: int
    max_jacobian_error: float
    max_jacobian: float
    max_batch_mismatch: float
    special_configurations: int


class LimitReport(NamedTuple):
    """What :func:`check_limit` measured.

    Attributes:
        configurations: configurations checked (random, singular and at the limits).
        max_box_violation: max over the box of ``G qdot - h`` (<= 0 when the box lies in the polytope).
        inequalities: total number of rows of G seen.
        outside_points_accepted: sampled points outside the box that satisfy ``G qdot <= h``
            (0 is required when ``exact=True``).
    """

    configurations: int
    max_box_violation: float
    inequalities: int
    outside_points_accepted: int


# ---- finite differences --------------------------------------------------------------
def _steps(x: NDArray[np.float64], i: int, eps: float) -> NDArray[np.float64]:
    """Absolute step along coordinate i, shape x.shape[:-1]: eps max(1, |x_i|), exactly representable."""
    h = eps * np.maximum(1.0, np.abs(x[..., i]))
    return (x[..., i] + h) - x[..., i]


def _shifted(x: NDArray[np.float64], i: int, d: NDArray[np.float64]) -> NDArray[np.float64]:
    y = x.copy()
    y[..., i] += d
    return y


def numjac(
    f: Callable[[NDArray[np.float64]], ArrayLike],
    x: ArrayLike,
    eps: float | None = None,
    method: Method = "central",
) -> NDArray[np.float64]:
    """Finite-difference Jacobian of f at x, batched over the leading axes of x.

    ``f`` maps x of shape (..., n) to an array of shape (..., *out) (a batched function:
    it is called ``2 n`` times, each on the whole batch; ``out`` may be empty for a
    scalar function). The step along coordinate i is ``eps * max(1, |x_i|)`` (rounded to
    a representable difference).

    Args:
        f: the function, batched over leading axes.
        x: the point(s) (..., n).
        eps: relative step; default ``eps_mach^(1/2)`` (forward), ``^(1/3)`` (central),
            ``^(1/5)`` (richardson).
        method: ``"forward"`` (O(h)), ``"central"`` (O(h^2)) or ``"richardson"``, the
            4-point stencil ``(-f(x+2h) + 8 f(x+h) - 8 f(x-h) + f(x-2h)) / 12h`` (O(h^4)).

    Returns:
        df/dx of shape (..., *out, n); for a scalar f, the gradient (..., n).

    Raises:
        ValueError: an unknown ``method``, a non-positive ``eps`` or a scalar ``x``.
    """
    if method not in DEFAULT_EPS:
        raise ValueError(f"method must be one of {sorted(DEFAULT_EPS)}, got {method!r}")
    xa = np.array(x, dtype=np.float64)
    if xa.ndim == 0:
        raise ValueError(f"x must have a last axis of coordinates, got a scalar {x!r}")
    h_rel = DEFAULT_EPS[method] if eps is None else float(eps)
    if not (np.isfinite(h_rel) and h_rel > 0):
        raise ValueError(f"eps must be a positive finite number, got {eps!r}")
    batch, n = xa.shape[:-1], xa.shape[-1]
    f0 = np.asarray(f(xa), dtype=np.float64) if method == "forward" else None
    cols = []
    for i in range(n):
        h = _steps(xa, i, h_rel)
        if method == "forward":
            assert f0 is not None
            d = np.asarray(f(_shifted(xa, i, h)), dtype=np.float64) - f0
        elif method == "central":
            d = np.asarray(f(_shifted(xa, i, h)), dtype=np.float64) - np.asarray(
                f(_shifted(xa, i, -h)), dtype=np.float64
            )
            h = 2.0 * h
        else:
            fp1, fm1 = (np.asarray(f(_shifted(xa, i, s * h)), dtype=np.float64) for s in (1.0, -1.0))
            fp2, fm2 = (np.asarray(f(_shifted(xa, i, s * h)), dtype=np.float64) for s in (2.0, -2.0))
            d = 8.0 * (fp1 - fm1) - (fp2 - fm2)
            h = 12.0 * h
        out_ndim = d.ndim - len(batch)
        cols.append(d / h.reshape(batch + (1,) * out_ndim))
    return np.stack(cols, axis=-1)


def numhess(
    f: Callable[[NDArray[np.float64]], ArrayLike],
    x: ArrayLike,
    eps: float | None = None,
    method: Method = "central",
) -> NDArray[np.float64]:
    """Finite-difference Hessian of a scalar f (or the derivative of a gradient).

    Differentiates f twice with :func:`numjac` (the inner one at its default step, the
    outer one with ``eps``, default ``eps_mach^(1/4)`` for central differences). For an
    analytic gradient g, ``numjac(g, x)`` is more accurate: use that when you have one.

    Args:
        f: a scalar function (..., n) -> (...).
        x: the point(s) (..., n).
        eps: relative step of the outer differentiation.
        method: stencil of the outer differentiation (see :func:`numjac`).

    Returns:
        The symmetrised Hessian (..., n, n).
    """
    outer = _EPS_MACH ** (1 / 4) if eps is None and method == "central" else eps
    H = numjac(lambda y: numjac(f, y, method="richardson"), x, eps=outer, method=method)
    return 0.5 * (H + np.swapaxes(H, -1, -2))


def _vee(S: NDArray[np.float64]) -> NDArray[np.float64]:
    """Axial vector of the skew part of S (..., 3, 3) -> (..., 3)."""
    return 0.5 * np.stack(
        [S[..., 2, 1] - S[..., 1, 2], S[..., 0, 2] - S[..., 2, 0], S[..., 1, 0] - S[..., 0, 1]], -1
    )


def numjac_pose(
    fk: Callable[[NDArray[np.float64]], ArrayLike],
    q: ArrayLike,
    body: bool = False,
    eps: float | None = None,
    method: Method = "central",
) -> NDArray[np.float64]:
    """Geometric Jacobian (..., 6, n), rows [v; omega], from a pose function alone.

    With ``T = fk(q)`` (..., 4, 4) and its finite-difference derivative dT/dq_i:
    ``v_i = dp/dq_i`` and ``omega_i = vee(dR/dq_i R^T)`` (spatial: axes of the frame fk
    is expressed in), or, with ``body=True``, ``v_i = R^T dp/dq_i`` and
    ``omega_i = vee(R^T dR/dq_i)`` (axes of the moving frame, e.g. ``frame="tool"``).

    Args:
        fk: pose function (..., n) -> (..., 4, 4), batched.
        q: configuration(s) (..., n).
        body: express the columns in the moving frame.
        eps: relative step (see :func:`numjac`).
        method: stencil (see :func:`numjac`).

    Returns:
        The Jacobian (..., 6, n).
    """
    qa = np.asarray(q, dtype=np.float64)
    T = np.asarray(fk(qa), dtype=np.float64)
    dT = numjac(fk, qa, eps=eps, method=method)  # (..., 4, 4, n)
    R = T[..., :3, :3]
    dR = np.moveaxis(dT[..., :3, :3, :], -1, -3)  # (..., n, 3, 3)
    dp = dT[..., :3, 3, :]  # (..., 3, n)
    Rt = np.swapaxes(R, -1, -2)
    if body:
        v = Rt @ dp
        w = _vee(Rt[..., None, :, :] @ dR)  # (..., n, 3)
    else:
        v = dp
        w = _vee(dR @ Rt[..., None, :, :])
    return np.concatenate([v, np.swapaxes(w, -1, -2)], axis=-2)


# ---- configurations --------------------------------------------------------------------
def sample_configurations(
    arm: Arm, n: int = 20, rng: int | np.random.Generator = 0, margin: float = 0.05, min_sigma: float = 0.02
) -> NDArray[np.float64]:
    """``n`` random configurations (n, 7) within the limits shrunk by ``margin`` rad, sigma_min(J) > min_sigma.

    Args:
        arm: the arm.
        n: how many.
        rng: a seed or a generator (a fixed seed gives the same configurations every run).
        margin: distance kept from every joint limit (rad), >> any finite-difference step.
        min_sigma: smallest singular value of the base Jacobian the configurations keep.

    Returns:
        Configurations (n, 7).
    """
    gen = np.random.default_rng(rng)
    lo, hi = np.asarray(arm.lower) + margin, np.asarray(arm.upper) - margin
    good = np.empty((0, arm.n))
    for _ in range(100):
        cand = gen.uniform(lo, hi, size=(20 * n, arm.n))
        good = np.concatenate([good, cand[min_singular_value(arm.jacobian(cand)) > min_sigma]])
        if len(good) >= n:
            return good[:n]
    raise ContractError(f"found only {len(good)} of {n} configurations with sigma_min(J) > {min_sigma}")


def singular_configurations(arm: Arm, rng: int | np.random.Generator = 0) -> NDArray[np.float64]:
    """Configurations (k, 7) where derivatives tend to break: singular and at the joint limits.

    Rows: q = 0 (elbow straight), the arm stretched straight (theta_2 = -pi/2, exact rank
    loss on Baxter), an exact wrist singularity (theta_6 = 0) and a straight elbow
    (theta_4 = 0) on a random configuration, every joint at its lower and at its upper
    limit, and 1e-9 rad inside them. Each row is clipped into the limits.
    """
    gen = np.random.default_rng(rng)
    lo, hi = np.asarray(arm.lower, dtype=np.float64), np.asarray(arm.upper, dtype=np.float64)
    zero = np.zeros(arm.n)
    straight = zero.copy()
    straight[1] = -np.pi / 2
    wrist = gen.uniform(lo, hi)
    wrist[5] = 0.0
    elbow = gen.uniform(lo, hi)
    elbow[3] = 0.0
    rows = [zero, straight, wrist, elbow, lo, hi, lo + 1e-9, hi - 1e-9]
    return np.clip(np.array(rows), lo, hi)


# ---- contract checks -------------------------------------------------------------------
def _bind(method: Callable[..., Any], arm: Arm) -> Callable[[NDArray[np.float64]], Any]:
    """``method(q)`` or, when it takes two positional arguments, ``method(arm, q)``."""
    try:
        params = [
            p
            for p in inspect.signature(method).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
        ]
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        params = []
    if len(params) >= 2:
        return lambda q: method(arm, q)
    return method


def _label(obj: object) -> str:
    return getattr(obj, "name", None) or type(obj).__name__


def _fail(what: str, obj: object, msg: str) -> None:
    raise ContractError(f"{what} {_label(obj)!r}: {msg}")


def _worst(err: NDArray[np.float64]) -> tuple[int, float]:
    flat = err.reshape(len(err), -1).max(axis=1)
    k = int(np.argmax(flat))
    return k, float(flat[k])


def _configs(arm: Arm, q: ArrayLike | None, n: int, rng: int | np.random.Generator) -> NDArray[np.float64]:
    if q is None:
        return sample_configurations(arm, n, rng)
    Q = np.asarray(q, dtype=np.float64)
    return Q.reshape(-1, Q.shape[-1])


def check_objective(
    objective: Any,
    arm: Arm,
    q: ArrayLike | None = None,
    rng: int | np.random.Generator = 0,
    n: int = 20,
    rtol: float = 1e-6,
    atol: float = 1e-7,
    eps: float | None = None,
) -> ObjectiveReport:
    """The contract every secondary objective p(q) (see ``control.Objective``) must meet.

    ``objective`` needs ``value(arm, q) -> (...)`` and ``gradient(arm, q) -> (..., n)``,
    batched over configurations (..., n). Checked, in order:

    1. at the configurations ``q`` (default: ``n`` random non-singular ones within the
       limits, :func:`sample_configurations` with seed ``rng``): the value is finite with
       shape (k,), the gradient finite with shape (k, n);
    2. the gradient equals the central-difference :func:`numjac` of the value:
       ``|xi - xi_fd| <= atol + rtol |xi_fd|`` element-wise;
    3. one configuration at a time gives a scalar value and a (n,) gradient equal to
       the batched rows (to 1e-12 relative);
    4. at :func:`singular_configurations` (exact singularities, at and next to the
       joint limits): value and gradient are finite, no NaN.

    Args:
        objective: the objective.
        arm: the arm it is evaluated on.
        q: configurations (..., n) to compare derivatives at (None: random, seeded).
        rng: seed or generator for the random configurations.
        n: number of random configurations.
        rtol: relative tolerance on the gradient.
        atol: absolute tolerance on the gradient.
        eps: relative finite-difference step (default: that of ``numjac``).

    Returns:
        An :class:`ObjectiveReport`.

    Raises:
        ContractError: naming the objective, the check, the configuration and the error.
    """
    what = "objective"
    value, grad = _bind(objective.value, arm), _bind(objective.gradient, arm)
    Q = _configs(arm, q, n, rng)
    k, nq = Q.shape
    v = np.asarray(value(Q), dtype=np.float64)
    g = np.asarray(grad(Q), dtype=np.float64)
    if v.shape != (k,):
        _fail(what, objective, f"value of {k} configurations has shape {v.shape}, expected ({k},)")
    if g.shape != (k, nq):
        _fail(what, objective, f"gradient of {k} configurations has shape {g.shape}, expected ({k}, {nq})")
    for name, a in (("value", v), ("gradient", g)):
        if not np.isfinite(a).all():
            bad = int(np.argwhere(~np.isfinite(a.reshape(k, -1)).all(axis=1))[0, 0])
            _fail(what, objective, f"{name} is not finite at q = {Q[bad].tolist()}")
    fd = numjac(value, Q, eps=eps)
    err = np.abs(g - fd)
    excess = err - (atol + rtol * np.abs(fd))
    i, worst = _worst(excess)
    if worst > 0:
        j = int(np.argmax(excess[i]))
        _fail(
            what,
            objective,
            f"gradient[{j}] = {g[i, j]:.12g} but finite differences give {fd[i, j]:.12g} "
            f"(|error| {err[i, j]:.3g} > atol {atol:g} + rtol {rtol:g} |fd|) at q = {Q[i].tolist()}",
        )
    mismatch = 0.0
    for r in range(k):
        v1, g1 = np.asarray(value(Q[r]), dtype=np.float64), np.asarray(grad(Q[r]), dtype=np.float64)
        if v1.shape != () or g1.shape != (nq,):
            _fail(
                what,
                objective,
                f"one configuration gives value shape {v1.shape} (expected ()) and gradient shape "
                f"{g1.shape} (expected ({nq},))",
            )
        d = max(
            float(np.abs(v1 - v[r]) / max(1.0, abs(v[r]))),
            float(np.max(np.abs(g1 - g[r])) / max(1.0, float(np.max(np.abs(g[r]))))),
        )
        if d > 1e-12:
            _fail(
                what, objective, f"one configuration and the batch differ by {d:.3g} at q = {Q[r].tolist()}"
            )
        mismatch = max(mismatch, d)
    S = singular_configurations(arm, rng)
    for row in S:
        vs, gs = np.asarray(value(row), dtype=np.float64), np.asarray(grad(row), dtype=np.float64)
        if not (np.isfinite(vs).all() and np.isfinite(gs).all()):
            _fail(what, objective, f"value {vs} or gradient {gs} not finite at q = {row.tolist()}")
    return ObjectiveReport(k, float(err.max()), float(np.abs(g).max()), mismatch, len(S))


def check_task(
    task: Any,
    arm: Arm,
    q: ArrayLike | None = None,
    rng: int | np.random.Generator = 0,
    n: int = 20,
    rtol: float = 1e-6,
    atol: float = 1e-7,
    sign: float = 1.0,
    eps: float | None = None,
) -> TaskReport:
    """The contract of a primary task: its Jacobian is the derivative of its error.

    ``task`` needs ``dimension`` (int m), ``error(q) -> (..., m)`` and
    ``jacobian(q) -> (..., m, n)``, batched over configurations (..., n) (either method
    may instead take ``(arm, q)``). Checked: shapes and finite values at the
    configurations ``q`` (default: random, non-singular, seeded); ``sign * jacobian``
    equals :func:`numjac` of ``error`` (``|J - J_fd| <= atol + rtol |J_fd|``); one
    configuration at a time agrees with the batch; error and Jacobian are finite at
    :func:`singular_configurations`.

    Args:
        task: the task.
        arm: the arm (its limits and Jacobian choose the configurations).
        q: configurations (..., n) (None: random, seeded).
        rng: seed or generator.
        n: number of random configurations.
        rtol: relative tolerance on the Jacobian.
        atol: absolute tolerance on the Jacobian.
        sign: ``-1`` for a task whose error is "target minus current" and whose
            ``jacobian`` is that of the current value (then ``de/dq = -J``).
        eps: relative finite-difference step.

    Returns:
        A :class:`TaskReport`.

    Raises:
        ContractError: naming the task and what failed.
    """
    what = "task"
    m = getattr(task, "dimension", None)
    if not isinstance(m, int | np.integer) or isinstance(m, bool) or m < 1:
        _fail(what, task, f"dimension must be a positive integer, got {m!r}")
    error, jac = _bind(task.error, arm), _bind(task.jacobian, arm)
    Q = _configs(arm, q, n, rng)
    k, nq = Q.shape
    e = np.asarray(error(Q), dtype=np.float64)
    J = sign * np.asarray(jac(Q), dtype=np.float64)
    if e.shape != (k, m):
        _fail(what, task, f"error of {k} configurations has shape {e.shape}, expected ({k}, {m})")
    if J.shape != (k, m, nq):
        _fail(what, task, f"jacobian of {k} configurations has shape {J.shape}, expected ({k}, {m}, {nq})")
    if not (np.isfinite(e).all() and np.isfinite(J).all()):
        _fail(what, task, "error or jacobian is not finite at a regular configuration")
    fd = numjac(error, Q, eps=eps)
    err = np.abs(J - fd)
    excess = err - (atol + rtol * np.abs(fd))
    i, worst = _worst(excess)
    if worst > 0:
        r, c = np.unravel_index(int(np.argmax(excess[i])), (m, nq))
        _fail(
            what,
            task,
            f"jacobian[{r}, {c}] = {J[i, r, c]:.12g} but finite differences of the error give "
            f"{fd[i, r, c]:.12g} (|error| {err[i, r, c]:.3g}) at q = {Q[i].tolist()}",
        )
    mismatch = 0.0
    for r in range(k):
        e1, J1 = np.asarray(error(Q[r]), dtype=np.float64), sign * np.asarray(jac(Q[r]), dtype=np.float64)
        if e1.shape != (m,) or J1.shape != (m, nq):
            _fail(what, task, f"one configuration gives error {e1.shape} and jacobian {J1.shape}")
        d = max(float(np.abs(e1 - e[r]).max()), float(np.abs(J1 - J[r]).max()))
        if d > 1e-12 * max(1.0, float(np.abs(J[r]).max())):
            _fail(what, task, f"one configuration and the batch differ by {d:.3g} at q = {Q[r].tolist()}")
        mismatch = max(mismatch, d)
    S = singular_configurations(arm, rng)
    for row in S:
        if not (np.isfinite(np.asarray(error(row))).all() and np.isfinite(np.asarray(jac(row))).all()):
            _fail(what, task, f"error or jacobian not finite at q = {row.tolist()}")
    return TaskReport(k, float(err.max()), float(np.abs(J).max()), mismatch, len(S))


def check_limit(
    limit: Any,
    arm: Arm,
    q: ArrayLike | None = None,
    rng: int | np.random.Generator = 0,
    n: int = 20,
    exact: bool = True,
    samples: int = 2000,
    atol: float = 1e-9,
) -> LimitReport:
    """The contract of a joint-velocity limit: its box and its inequalities agree.

    ``limit`` needs, for one configuration q (n,) (or ``(arm, q)``):

    - ``bounds(q) -> (lower, upper)``: the box of allowed joint velocities, two (n,)
      arrays (rad/s; ``-inf`` / ``inf`` where a joint is not bounded), used by the
      closed-form uniform scaling;
    - ``inequalities(q) -> (G, h)``: G (k, n) and h (k,) with ``G qdot <= h`` the
      allowed velocities, for a QP (k may be 0).

    A :class:`baxter_redundancy.control.limits.Limit` (``box(arm, q, qdot_prev, dt)`` and
    ``inequalities(arm, q, qdot_prev, dt)``) is checked at rest (``qdot_prev = 0``) with
    dt = 10 ms.

    Checked at random configurations (seeded) and at :func:`singular_configurations`:
    shapes, no NaN, ``lower <= 0 <= upper`` (stopping is always allowed), ``h >= 0``
    within ``atol`` on every row but those the limit's ``classified_rows`` marks relaxable (a
    moving obstacle's: the QP relaxes them by the least each needs, so a predicted approach may
    ask for a retreat); every velocity in the box satisfies ``G qdot <= h`` (exactly: the
    maximum of each row over the box is computed); with ``exact=True`` (a limit that is
    a box), ``samples`` random velocities outside the box (within twice its size) each
    violate some inequality, and so does each face centre pushed out by 1e-6.

    Args:
        limit: the limit.
        arm: the arm.
        q: configurations (..., n) (None: random, seeded, plus the singular and at-limit ones).
        rng: seed or generator.
        n: number of random configurations.
        exact: the inequalities describe the box itself (not a larger polytope).
        samples: random outside points per configuration when ``exact``.
        atol: tolerance on ``G qdot <= h`` (rad/s-scaled units of h).

    Returns:
        A :class:`LimitReport`.

    Raises:
        ContractError: naming the limit, the configuration and what failed.
    """
    what = "limit"
    if hasattr(limit, "box"):  # the package's Limit: box(arm, q, qdot_prev, dt), at rest, dt 10 ms
        rest = np.zeros(arm.n)

        def bounds(qk: NDArray[np.float64]) -> Any:
            return limit.box(arm, qk, rest, 0.01)

        def ineq(qk: NDArray[np.float64]) -> Any:
            return limit.inequalities(arm, qk, rest, 0.01)
    else:
        bounds, ineq = _bind(limit.bounds, arm), _bind(limit.inequalities, arm)
    gen = np.random.default_rng(rng)
    Q = _configs(arm, q, n, rng)
    if q is None:
        Q = np.concatenate([Q, singular_configurations(arm, rng)])
    worst, rows, accepted = -np.inf, 0, 0
    for qk in Q:
        at = f"at q = {qk.tolist()}"
        lo, up = (np.asarray(b, dtype=np.float64) for b in bounds(qk))
        G, h = np.asarray(ineq(qk)[0], dtype=np.float64), np.asarray(ineq(qk)[1], dtype=np.float64)
        nq = qk.shape[-1]
        if lo.shape != (nq,) or up.shape != (nq,):
            _fail(what, limit, f"bounds have shapes {lo.shape}, {up.shape}, expected ({nq},) {at}")
        if G.ndim != 2 or G.shape[1] != nq or h.shape != (G.shape[0],):
            _fail(
                what,
                limit,
                f"inequalities have shapes G {G.shape}, h {h.shape}, expected (k, {nq}), (k,) {at}",
            )
        if np.isnan(lo).any() or np.isnan(up).any() or not np.isfinite(G).all() or np.isnan(h).any():
            _fail(what, limit, f"bounds or inequalities contain NaN (or G is infinite) {at}")
        if np.any(lo > atol) or np.any(up < -atol):
            j = int(np.argmax(np.maximum(lo, -up)))
            _fail(what, limit, f"joint {j} box [{lo[j]:.6g}, {up[j]:.6g}] rad/s excludes qdot = 0 {at}")
        # rows the limit marks relaxable (``classified_rows``: a moving obstacle's, which the QP relaxes
        # by the least each needs) may exclude rest (a predicted approach asks for a retreat); the
        # contract below holds for every other row
        hard = np.ones(len(h), dtype=bool)
        classify = getattr(limit, "classified_rows", None)
        if classify is not None and len(h):
            moving = np.asarray(classify(arm, qk)[2], dtype=bool)
            if moving.shape == h.shape:
                hard = ~moving
        if np.any((h < -atol) & hard):
            r = int(np.argmin(np.where(hard, h, np.inf)))
            _fail(what, limit, f"inequality {r} has h = {h[r]:.6g} < 0: qdot = 0 violates it {at}")
        rows += len(h)
        G, h = G[hard], h[hard]
        if len(h):
            # max of G_r qdot over the box, taking 0 * inf as 0
            with np.errstate(invalid="ignore"):
                top = np.where(G > 0, G * up, np.where(G < 0, G * lo, 0.0)).sum(axis=1)
            viol = top - h
            r = int(np.argmax(viol))
            worst = max(worst, float(viol[r]))
            if viol[r] > atol * max(1.0, float(np.abs(h[r])) if np.isfinite(h[r]) else 1.0):
                _fail(
                    what,
                    limit,
                    f"the box [{lo.tolist()}, {up.tolist()}] reaches G[{r}] qdot = {top[r]:.9g} > h = {h[r]:.9g} {at}",
                )
        if exact:
            fin_lo, fin_up = np.where(np.isfinite(lo), lo, -1e3), np.where(np.isfinite(up), up, 1e3)
            mid, half = 0.5 * (fin_lo + fin_up), 0.5 * (fin_up - fin_lo) + 1e-6
            pts = [
                np.where(np.arange(nq) == j, b, mid)
                for j in range(nq)
                for b in (fin_lo[j] - 1e-6, fin_up[j] + 1e-6)
            ]
            pts = [p for p in pts if not np.all((p >= lo) & (p <= up))]
            P = mid + gen.uniform(-2.0, 2.0, size=(samples, nq)) * half
            outside = ~np.all((P >= lo) & (P <= up), axis=1)
            P = np.concatenate([np.array(pts).reshape(-1, nq), P[outside]])
            ok = np.all(P @ G.T <= h + atol, axis=1) if len(h) else np.ones(len(P), bool)
            accepted += int(ok.sum())
            if ok.any():
                p = P[int(np.argmax(ok))]
                _fail(what, limit, f"qdot = {p.tolist()} lies outside the box yet satisfies G qdot <= h {at}")
    return LimitReport(len(Q), float(worst), rows, accepted)
