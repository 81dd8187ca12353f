"""The small numba kernels of the closed-form step: robust J+, null-space projection, SNS.

:mod:`._step` composes them (with the kinematics of :mod:`baxter_redundancy.kinematics._kernels`)
into the compiled step; ``tests/_reference_step.py`` is the numpy reference the tests compare the
whole step against. Thesis (1.36), (3.3), (3.4).

Pseudo-inverse. With the Gram-Schmidt factor ``J = L Qr`` (``L`` lower triangular,
``Qr`` orthonormal rows, :func:`~baxter_redundancy.kinematics._kernels.gram_lower`),
``J+ = Qr^T L^-1`` and the null-space projector is ``I - J+ J = I - Qr^T Qr``
(:func:`reorthonormalise`, :func:`project_null`): two triangular/orthogonal operations, no
inverse of ``J J^T``. The damped-least-squares method uses the SVD (:func:`svd_solve`):
``J+_lambda = sum_k s_k / (s_k^2 + lambda^2) v_k u_k^T`` with the adaptive damping
``lambda^2 = (1 - (s_min / eps)^2) lambda_max^2`` when ``s_min < eps`` (else 0; then the
Moore-Penrose pseudo-inverse with singular values below ``rcond * s_max`` truncated).
The exact method ('pinv') degrades the same way: its fast branch runs only while the
lower bound ``1 / ||L^-1||_F`` of ``s_min`` is at least ``eps``; below, the SVD branch
applies the same adaptive damping, which is 0 at ``s_min = eps`` and grows smoothly to
``lambda_max`` at ``s_min = 0`` (no abrupt switch between branches).

Joint constraints. Each joint's command is kept in a box ``[lo_j, hi_j]`` (the step's
``joint_box``): the speed limit, the acceleration bound ``|qdot - qdot_prev| <= a_max dt`` and
the joint limits with braking (a joint moving towards a limit must be able to stop before it
with the deceleration ``a_max``: ``v dt + v^2 / (2 a_max) <= room``). The box is enforced by
saturation in the null space (:func:`sns`; Flacco, Khatib and De Luca 2012, "SNS"): the task
velocity is scaled by the largest ``s`` in [0, 1] that fits; if ``s < 1``, the most critical
joint is clamped at its bound, its column removed, and the task is resolved again with the
others (at most n times). The best scaled solution is kept; the task direction
``J qdot = s rdot`` is preserved whenever a solution exists, otherwise the command is
clamped joint by joint (flagged in the diagnostics).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from baxter_redundancy import _numba_cache
from baxter_redundancy.kinematics import _kernels as _kin
from baxter_redundancy.kinematics._kernels import gram_lower

_numba_cache.drop_stale(__file__, _kin)  # the kernels here compile gram_lower in


@njit(cache=True)
def reorthonormalise(Qr, L, rcond):  # pragma: no cover - compiled
    """Second Gram-Schmidt pass on the rows of Qr ('twice is enough').

    Rows whose factor ``L[k, k]`` is below ``rcond * max diag(L)`` are set to zero,
    so ``Qr`` spans the numerical row space of J. Returns the number of kept rows.
    """
    m, n = Qr.shape
    dmax = 0.0
    for k in range(m):
        dmax = max(dmax, L[k, k])
    rank = 0
    for k in range(m):
        if L[k, k] <= rcond * dmax:
            for c in range(n):
                Qr[k, c] = 0.0
            continue
        for r in range(k):
            s = 0.0
            for c in range(n):
                s += Qr[r, c] * Qr[k, c]
            for c in range(n):
                Qr[k, c] -= s * Qr[r, c]
        s = 0.0
        for c in range(n):
            s += Qr[k, c] * Qr[k, c]
        nk = np.sqrt(s)
        if nk < 0.5:  # the row was (numerically) dependent on the kept ones
            for c in range(n):
                Qr[k, c] = 0.0
            continue
        for c in range(n):
            Qr[k, c] /= nk
        rank += 1
    return rank


@njit(cache=True)
def project_null(Qr, x, out):  # pragma: no cover - compiled
    """out = (I - Qr^T Qr) x: the component of x (n,) in the null space of J = L Qr."""
    m, n = Qr.shape
    for c in range(n):
        out[c] = x[c]
    for k in range(m):
        s = 0.0
        for c in range(n):
            s += Qr[k, c] * x[c]
        for c in range(n):
            out[c] -= s * Qr[k, c]


@njit(cache=True, inline="always")
def damping2(smin, lam_max, eps):  # pragma: no cover - compiled
    """lambda^2 of the adaptive damping: 0 while s_min >= eps (or lam_max <= 0), then
    (1 - (s_min / eps)^2) lam_max^2."""
    if lam_max > 0.0 and smin < eps:
        r = smin / eps
        return (1.0 - r * r) * lam_max * lam_max
    return 0.0


@njit(cache=True, inline="always")
def inverse_gain(sk, lam2, smax, rcond):  # pragma: no cover - compiled
    """The factor of singular value ``sk`` in J+_lambda: sk / (sk^2 + lambda^2) when damped,
    else 1 / sk, or 0 for a value below rcond s_max (truncated pseudo-inverse)."""
    if lam2 > 0.0:
        return sk / (sk * sk + lam2)
    if sk > rcond * smax and sk > 0.0:
        return 1.0 / sk
    return 0.0


@njit(cache=True)
def svd_solve(J, rdot, lam_max, eps, rcond, out):  # pragma: no cover - compiled
    """out = J+_lambda rdot from the SVD of J (m, n), m <= n. Returns (lambda, s_min).

    ``lam_max <= 0``: truncated Moore-Penrose pseudo-inverse (s < rcond s_max dropped).
    Otherwise damped least squares with the adaptive damping of the module doc.
    """
    m, n = J.shape
    U, s, Vt = np.linalg.svd(J)
    smin = s[m - 1]
    smax = s[0]
    lam2 = damping2(smin, lam_max, eps)
    for c in range(n):
        out[c] = 0.0
    for k in range(m):
        g = inverse_gain(s[k], lam2, smax, rcond)
        if g == 0.0:
            continue
        t = 0.0
        for a in range(m):
            t += U[a, k] * rdot[a]
        t *= g
        for c in range(n):
            out[c] += t * Vt[k, c]
    return np.sqrt(lam2), smin


@njit(cache=True)
def svd_solve2(J, r1, r2, lam_max, eps, rcond, o1, o2):  # pragma: no cover - compiled
    """o1 = J+_lambda r1 and o2 = J+_lambda r2 from one SVD of J (m, n), as :func:`svd_solve`.

    Returns (lambda, s_min, s_max).
    """
    m, n = J.shape
    U, s, Vt = np.linalg.svd(J)
    smin = s[m - 1]
    smax = s[0]
    lam2 = damping2(smin, lam_max, eps)
    for c in range(n):
        o1[c] = 0.0
        o2[c] = 0.0
    for k in range(m):
        g = inverse_gain(s[k], lam2, smax, rcond)
        if g == 0.0:
            continue
        t1 = 0.0
        t2 = 0.0
        for a in range(m):
            t1 += U[a, k] * r1[a]
            t2 += U[a, k] * r2[a]
        t1 *= g
        t2 *= g
        for c in range(n):
            o1[c] += t1 * Vt[k, c]
            o2[c] += t2 * Vt[k, c]
    return np.sqrt(lam2), smin, smax


@njit(cache=True, inline="always")
def lower_inverse(L, Linv):  # pragma: no cover - compiled
    """Linv = L^-1 for a lower-triangular L (m, m) by forward substitution, column by column (the
    entries on and below the diagonal; those above are not written). Returns ``||L^-1||_F^2``:
    ``1 / ||L^-1||_F`` is a lower bound of s_min of ``J = L Qr`` (inf when a diagonal entry is 0)."""
    m = L.shape[0]
    fro = 0.0
    for col in range(m):
        for r in range(col, m):
            s = 1.0 if r == col else 0.0
            for t in range(col, r):
                s -= L[r, t] * Linv[t, col]
            if L[r, r] > 0.0:
                s /= L[r, r]
            else:
                s = np.inf
            Linv[r, col] = s
            fro += s * s
    return fro


@njit(cache=True)
def exact_solve2(J, r1, r2, eps, L, Qr, Linv, o1, o2):  # pragma: no cover - compiled
    """o1 = J+ r1 and o2 = J+ r2 as ``Qr^T L^-1 r`` (``J = L Qr``, :func:`gram_lower`) when the bound
    ``1 / ||L^-1||_F <= s_min(J)`` is at least ``eps``; returns False (o1, o2 untouched) otherwise.

    Where it returns True, s_min >= eps: the adaptive damping of :func:`svd_solve2` is 0 and its
    result is this exact J+ (to rounding); the SVD is needed only below. (The main step's
    :func:`~baxter_redundancy.control.resolvers._step.task_solve` makes the same choice.)
    ``L``, ``Qr``, ``Linv``: workspaces (m, m), (m, n), (m, m).
    """
    m, n = J.shape
    gram_lower(J, L, Qr)
    fro = lower_inverse(L, Linv)
    if not (eps > 0.0 and np.isfinite(fro) and fro * eps * eps <= 1.0):
        return False
    for c in range(n):
        o1[c] = 0.0
        o2[c] = 0.0
    for r in range(m):
        y1 = 0.0
        y2 = 0.0
        for t in range(r + 1):
            y1 += Linv[r, t] * r1[t]
            y2 += Linv[r, t] * r2[t]
        for c in range(n):
            o1[c] += Qr[r, c] * y1
            o2[c] += Qr[r, c] * y2
    return True


@njit(cache=True)
def sns(Jm, rdot, a0, qN, lo, hi, lam0, lam_max, eps, rcond, cmd, exact_first=False):  # pragma: no cover
    """Saturation in the null space: the command ``b + s a`` within [lo, hi] with the largest s.

    ``a0`` (n,) is J+ rdot, ``qN`` (n,) the null-space motion (J qN = 0; modified: clamped
    joints get their bound). Returns ``(s, clamped, lam, svd_ran, partial)``; s < 0: no
    solution fits (cmd then holds the last unscaled ``b + a``); partial: a reduced problem
    lost rank and was solved in the damped least-squares sense (J qdot != s rdot).

    Each reduced problem is solved by the SVD (:func:`svd_solve2`). With ``exact_first``, a
    well-conditioned one (s_min >= eps) is solved by :func:`exact_solve2` instead: the same J+
    to rounding at a fraction of the cost (svd_ran then counts only the SVD's solves). The
    closed form keeps the SVD: over a run, its clamp decisions amplify a change of rounding into
    visibly different thesis figures (the body-Y run's clearance 34.3 -> 35.5 mm); the
    Maciejewski-Klein step, where SNS runs on about half the steps, asks for it.
    """
    m, n = Jm.shape
    av = a0.copy()
    bv = qN.copy()
    cv = np.empty(n)
    free = np.ones(n, dtype=np.bool_)
    Jw = np.empty((m, n))
    rhs = np.empty(m)
    Lw = np.empty((m, m))
    Qw = np.empty((m, n))
    Linv = np.empty((m, m))
    nclamp = 0
    best_clamp = 0
    lam = lam0
    sing = 0.0
    partial = 0.0
    best_s = -1.0
    for it in range(n + 1):
        if it > 0:  # resolve with the clamped columns removed
            for r in range(m):
                s = 0.0
                for c in range(n):
                    Jw[r, c] = Jm[r, c] if free[c] else 0.0
                    s += Jm[r, c] * qN[c]
                rhs[r] = s
            # well conditioned (s_min >= eps): the exact J+ without an SVD. Else the SVD: the
            # reduced problem is damped only where the full one is (lam0 > 0); otherwise exact,
            # and SNS stops where the clamped columns cost the task rank
            if exact_first and exact_solve2(Jw, rdot, rhs, eps, Lw, Qw, Linv, av, cv):
                lam_it = 0.0
            else:
                lam_it, smin_w, smax_w = svd_solve2(
                    Jw, rdot, rhs, lam_max if lam0 > 0.0 else 0.0, eps, rcond, av, cv
                )
                if lam0 == 0.0 and not smin_w > 1e-8 * smax_w:
                    # the clamped columns cost the task rank: the damped least-squares
                    # solution realises what the free joints can (the task is infeasible)
                    if lam_max <= 0.0 or best_s > 0.0:  # keep a direction-preserving solution
                        break
                    lam_it, smin_w, smax_w = svd_solve2(Jw, rdot, rhs, lam_max, eps, rcond, av, cv)
                    partial = 1.0
                sing = 1.0
            lam = lam_it
            for c in range(n):
                if free[c]:
                    bv[c] = qN[c] - cv[c]
                else:
                    bv[c] = qN[c]
                    av[c] = 0.0
        s_up = 1.0
        s_lo = 0.0
        crit = -1
        crit_hi = True
        for c in range(n):
            if not free[c]:
                continue
            ac = av[c]
            bc = bv[c]
            if ac > 0.0:
                u = (hi[c] - bc) / ac
                low = (lo[c] - bc) / ac
            elif ac < 0.0:
                u = (lo[c] - bc) / ac
                low = (hi[c] - bc) / ac
            elif lo[c] <= bc <= hi[c]:
                u = np.inf
                low = -np.inf
            else:
                u = -np.inf
                low = -np.inf
            if u < s_up:
                s_up = u
                crit = c
                crit_hi = ac > 0.0 if ac != 0.0 else bc > hi[c]
            if low > s_lo:
                s_lo = low
        if s_up >= 1.0 and s_lo <= 1.0:
            best_s = 1.0
            best_clamp = nclamp
            for c in range(n):
                cmd[c] = bv[c] + av[c]
            break
        if s_up >= s_lo and s_up > best_s:
            best_s = s_up
            best_clamp = nclamp
            for c in range(n):
                cmd[c] = bv[c] + s_up * av[c]
        if crit < 0 or n - nclamp - 1 < m:
            break
        free[crit] = False  # clamp the most critical joint at the bound it reaches
        qN[crit] = hi[crit] if crit_hi else lo[crit]
        nclamp += 1
    if best_s < 0.0:
        for c in range(n):
            cmd[c] = bv[c] + av[c]
    return best_s, best_clamp, lam, sing, partial


@njit(cache=True)
def fits_unscaled(a, b, lo, hi):  # pragma: no cover - compiled
    """True if ``b + a`` lies in every box [lo, hi]: the first test of :func:`sns`, same arithmetic.

    Written as :func:`sns` computes it (``(hi - b) / a >= 1`` and ``(lo - b) / a <= 1``), so that
    the fast path takes exactly the cases where :func:`sns` returns ``s = 1`` at once.
    """
    n = a.shape[0]
    for c in range(n):
        ac = a[c]
        bc = b[c]
        if ac > 0.0:
            if (hi[c] - bc) / ac < 1.0 or (lo[c] - bc) / ac > 1.0:
                return False
        elif ac < 0.0:
            if (lo[c] - bc) / ac < 1.0 or (hi[c] - bc) / ac > 1.0:
                return False
        elif not (lo[c] <= bc <= hi[c]):
            return False
    return True
