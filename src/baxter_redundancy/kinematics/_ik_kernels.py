"""Numba kernels of the numerical IK (Levenberg-Marquardt with random restarts).

The kinematics come from :mod:`baxter_redundancy.kinematics._kernels`
(``frames_one``, ``tool_pose``, ``jacobian_one``): this module holds only the
solver, never a second copy of the chain maths.

Pose error of a configuration with tool pose ``T`` against a target ``Tt``
(both in the arm base frame {0}):

* ``e[0:3] = p_t - p`` (m);
* ``e[3:6] = log(R_t R^T)`` (rad), the rotation vector in {0} that turns ``R``
  into ``R_t``. With the geometric Jacobian (rows [v; omega] in {0}) a small
  joint step ``dq`` changes the error by ``-J dq`` to first order.

The step is damped least squares ``dq = J^T (J J^T + lam I)^-1 e`` (the same as
``(J^T J + lam I)^-1 J^T e``), with ``lam`` adapted as in Levenberg-Marquardt:
an improving step is taken and ``lam`` shrinks, a worsening one is rejected and
``lam`` grows. Steps are projected onto the joint limits. An attempt that stalls
(``lam`` too large or too many iterations) is restarted from a random
configuration drawn uniformly within the limits by a counter-based generator
(splitmix64), so a run is reproducible from one integer seed, also in parallel.

All kernels compile lazily on first call and are cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from baxter_redundancy import _numba_cache
from baxter_redundancy.kinematics import _kernels, _so3
from baxter_redundancy.kinematics._kernels import frames_one, jacobian_one, tool_pose
from baxter_redundancy.kinematics._so3 import pose_error

_numba_cache.drop_stale(__file__, _kernels, _so3)

# Indices into the ``info`` array of :func:`solve_one`.
INFO_POS_ERR = 0  # position error of the best configuration (m)
INFO_ROT_ERR = 1  # orientation error of the best configuration (rad)
INFO_ITERS = 2  # LM iterations used (all attempts)
INFO_ATTEMPTS = 3  # attempts made (1 + restarts)
INFO_COST = 4  # best residual norm used for "closest configuration"
INFO_SIZE = 5

# Position error (m) above which the LM step uses the error scaled to this length.
FAR = 1e3

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_STREAM = np.uint64(0xD1B54A32D192ED03)


@njit(cache=True)
def uniform01(state):  # pragma: no cover - compiled
    """Next double in [0, 1) of the splitmix64 stream ``state`` (uint64 array of 1)."""
    z = state[0] + _GOLDEN
    state[0] = z
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def stream_state(seed, k, state):  # pragma: no cover - compiled
    """Set ``state`` to an independent stream number ``k`` of the integer ``seed``."""
    state[0] = np.uint64(seed) ^ (np.uint64(k + 1) * _STREAM)
    uniform01(state)


@njit(cache=True)
def evaluate(q, Tt, dh, tool, F, T, e, position_only):  # pragma: no cover - compiled
    """FK of ``q`` and its error against ``Tt``; return (cost, |dp|, angle)."""
    n = dh.shape[0]
    frames_one(q, dh, F)
    tool_pose(F[n], tool, T)
    dp, th = pose_error(T, Tt, e)
    if position_only:
        return dp, dp, th
    if dp < 1e150:
        return np.sqrt(dp * dp + th * th), dp, th
    return math.hypot(dp, th), dp, th  # dp * dp would overflow


@njit(cache=True)
def dls_step(J, e, m, lam, A, y, dq):  # pragma: no cover - compiled
    """dq = J[:m]^T (J[:m] J[:m]^T + lam I)^-1 e[:m] by Cholesky of the m x m system."""
    n = J.shape[1]
    for r in range(m):
        for c in range(r + 1):
            s = 0.0
            for k in range(n):
                s += J[r, k] * J[c, k]
            A[r, c] = s
        A[r, r] += lam
    # Cholesky A = L L^T in the lower triangle.
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if s <= 0.0:
            return False
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, m):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / d
    for i in range(m):  # L z = e
        s = e[i]
        for k in range(i):
            s -= A[i, k] * y[k]
        y[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):  # L^T y = z
        s = y[i]
        for k in range(i + 1, m):
            s -= A[k, i] * y[k]
        y[i] = s / A[i, i]
    for k in range(n):
        s = 0.0
        for r in range(m):
            s += J[r, k] * y[r]
        dq[k] = s
    return True


@njit(cache=True)
def lm_attempt(
    Tt, q_io, dh, tool, lower, upper, position_only, tol_p, tol_r, max_iter, max_step
):  # pragma: no cover - compiled
    """One LM descent from ``q_io`` (updated in place). Return (converged, cost, dp, angle, iters)."""
    n = dh.shape[0]
    q = q_io.copy()
    m = 3 if position_only else 6
    F = np.empty((n + 1, 4, 4))
    Fn = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    Tn = np.empty((4, 4))
    J = np.empty((6, n))
    e = np.empty(6)
    en = np.empty(6)
    A = np.empty((6, 6))
    y = np.empty(6)
    dq = np.empty(n)
    qn = np.empty(n)
    es = np.empty(6)
    cost, dp, th = evaluate(q, Tt, dh, tool, F, T, e, position_only)
    lam = 1e-3
    it = 0
    while it < max_iter:
        if dp <= tol_p and (position_only or th <= tol_r):
            q_io[:] = q
            return True, cost, dp, th, it
        it += 1
        jacobian_one(F, T[:3, 3], J)
        # A target far beyond reach (|dp| > FAR m): only the direction of the step
        # matters (the trust region caps its length), so the error is scaled down,
        # which keeps the step finite for any finite target.
        g = FAR / dp if dp > FAR else 1.0
        for r in range(6):
            es[r] = e[r] * g
        if not dls_step(J, es, m, lam, A, y, dq):
            lam *= 10.0
            continue
        # Active set: a joint at a limit whose step points out of the range is locked
        # (its column removed) and the step recomputed, so the others compensate.
        for _ in range(n):
            locked = False
            for k in range(n):
                if (q[k] <= lower[k] and dq[k] < 0.0) or (q[k] >= upper[k] and dq[k] > 0.0):
                    if J[0, k] != 0.0 or J[3, k] != 0.0 or J[5, k] != 0.0:
                        for r in range(6):
                            J[r, k] = 0.0
                        locked = True
            if not locked:
                break
            if not dls_step(J, es, m, lam, A, y, dq):
                break
        # Trust region in joint space: cap the step length (rad).
        s = 0.0
        for k in range(n):
            s += dq[k] * dq[k]
        s = np.sqrt(s)
        f = max_step / s if s > max_step else 1.0
        for k in range(n):
            x = q[k] + f * dq[k]
            if x < lower[k]:
                x = lower[k]
            elif x > upper[k]:
                x = upper[k]
            qn[k] = x
        cn, dpn, thn = evaluate(qn, Tt, dh, tool, Fn, Tn, en, position_only)
        if cn < cost:
            q, qn = qn, q
            F, Fn = Fn, F
            T, Tn = Tn, T
            e, en = en, e
            cost, dp, th = cn, dpn, thn
            lam = max(lam * 0.2, 1e-12)
        else:
            lam *= 8.0
            if lam > 1e4:
                break
    converged = dp <= tol_p and (position_only or th <= tol_r)
    q_io[:] = q
    return converged, cost, dp, th, it


@njit(cache=True)
def solve_one(
    Tt,
    q0,
    use_q0,
    dh,
    tool,
    lower,
    upper,
    position_only,
    tol_p,
    tol_r,
    max_iter,
    max_attempts,
    max_step,
    state,
    q_best,
    info,
):  # pragma: no cover - compiled
    """Up to ``max_attempts`` LM descents; return True when the tolerance is met.

    The first attempt starts at ``q0`` when ``use_q0``, the others at random
    configurations from the stream ``state``. ``q_best`` (n,) and ``info``
    (INFO_SIZE,) carry the best configuration found and its errors across calls:
    set ``info[INFO_COST] = inf`` before the first call.
    """
    n = dh.shape[0]
    q = np.empty(n)
    for a in range(max_attempts):
        if a == 0 and use_q0:
            for k in range(n):
                q[k] = min(max(q0[k], lower[k]), upper[k])
        else:
            for k in range(n):
                q[k] = lower[k] + (upper[k] - lower[k]) * uniform01(state)
        ok, cost, dp, th, it = lm_attempt(
            Tt, q, dh, tool, lower, upper, position_only, tol_p, tol_r, max_iter, max_step
        )
        info[INFO_ITERS] += it
        info[INFO_ATTEMPTS] += 1
        # the first attempt is always recorded, so the residuals are never left unset
        if ok or cost < info[INFO_COST] or info[INFO_ATTEMPTS] == 1:
            info[INFO_COST] = cost
            info[INFO_POS_ERR] = dp
            info[INFO_ROT_ERR] = th
            for k in range(n):
                q_best[k] = q[k]
        if ok:
            return True
    return False


@njit(cache=True)
def init_many(seed, states, infos, ok):  # pragma: no cover - compiled
    """Prepare :func:`solve_many_chunk`: stream ``k`` of ``seed`` in ``states[k]``, empty infos."""
    for k in range(states.shape[0]):
        stream_state(seed, k, states[k : k + 1])
        infos[k, :] = 0.0
        infos[k, INFO_COST] = np.inf
        ok[k] = False


@njit(cache=True, parallel=True)
def solve_many_chunk(
    Tts,
    Q0,
    use_q0,
    dh,
    tool,
    lower,
    upper,
    position_only,
    tol_p,
    tol_r,
    max_iter,
    chunk,
    max_attempts,
    max_step,
    states,
    Q_best,
    infos,
    ok,
):  # pragma: no cover - compiled
    """Up to ``chunk`` more attempts for each unsolved target of ``Tts`` (N, 4, 4), in parallel.

    Called repeatedly (from Python, so that Ctrl-C is seen between calls) after
    :func:`init_many`; target ``k`` continues its own stream ``states[k]`` (stream ``k`` of
    the seed), so the answers do not depend on the chunk size nor on the thread count.
    Returns the number of targets still unsolved with attempts left.
    """
    N = Tts.shape[0]
    left = np.zeros(N, dtype=np.int64)
    for k in prange(N):
        done = int(infos[k, INFO_ATTEMPTS])
        if ok[k] or done >= max_attempts:
            continue
        ok[k] = solve_one(
            Tts[k],
            Q0[k],
            use_q0 and done == 0,
            dh,
            tool,
            lower,
            upper,
            position_only,
            tol_p,
            tol_r,
            max_iter,
            min(chunk, max_attempts - done),
            max_step,
            states[k : k + 1],
            Q_best[k],
            infos[k],
        )
        if not ok[k] and infos[k, INFO_ATTEMPTS] < max_attempts:
            left[k] = 1
    return left.sum()


@njit(cache=True)
def newton_project(
    Tt, q, dh, tool, lower, upper, tol, max_iter, position_only
):  # pragma: no cover - compiled
    """Gauss-Newton re-projection of ``q`` (in place) onto the pose ``Tt``.

    Minimum-norm steps ``dq = J^+ e`` (tiny damping), so the correction is
    orthogonal to the null space of J: the corrector of the self-motion tracer.
    Joint limits are not enforced here (the caller checks them).
    Returns (|dp| (m), angle (rad), iterations).
    """
    n = dh.shape[0]
    m = 3 if position_only else 6
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    e = np.empty(6)
    A = np.empty((6, 6))
    y = np.empty(6)
    dq = np.empty(n)
    _cost, dp, th = evaluate(q, Tt, dh, tool, F, T, e, position_only)
    it = 0
    while it < max_iter and (dp > tol or ((not position_only) and th > tol)):
        it += 1
        jacobian_one(F, T[:3, 3], J)
        if not dls_step(J, e, m, 1e-12, A, y, dq):
            break
        for k in range(n):
            q[k] += dq[k]
        _cost, dp, th = evaluate(q, Tt, dh, tool, F, T, e, position_only)
    return dp, th, it


# Status codes of check_transforms.
POSE_OK = 0
POSE_NOT_FINITE = 1
POSE_LAST_ROW = 2
POSE_NOT_ROTATION = 3


@njit(cache=True)
def check_transforms(Ts, tol):  # pragma: no cover - compiled
    """Return (status, index) of the first malformed 4x4 transform of ``Ts`` (N, 4, 4).

    Checks: finite entries; last row [0, 0, 0, 1]; rotation block with
    |R^T R - I| <= tol entry-wise and det R > 0.
    """
    for k in range(Ts.shape[0]):
        for r in range(4):
            for c in range(4):
                if not np.isfinite(Ts[k, r, c]):
                    return POSE_NOT_FINITE, k
        if (
            abs(Ts[k, 3, 0]) > 1e-9
            or abs(Ts[k, 3, 1]) > 1e-9
            or abs(Ts[k, 3, 2]) > 1e-9
            or abs(Ts[k, 3, 3] - 1.0) > 1e-9
        ):
            return POSE_LAST_ROW, k
        for a in range(3):
            for b in range(a, 3):
                s = 0.0
                for r in range(3):
                    s += Ts[k, r, a] * Ts[k, r, b]
                if abs(s - (1.0 if a == b else 0.0)) > tol:
                    return POSE_NOT_ROTATION, k
        R = Ts[k]
        det = (
            R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
            - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
            + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
        )
        if det <= 0.0:
            return POSE_NOT_ROTATION, k
    return POSE_OK, -1
