"""Numba kernels: the one implementation of the chain maths.

A chain is passed as its kernel table ``dh``, one row per joint, in one of two forms told
apart by the table's width:

* ``(n, 5)``, modified DH (thesis (1.17)-(1.19)), columns
  ``cos(alpha), sin(alpha), a, d, theta_offset``:
  ``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i + offset_i) TransZ(d_i)``;
* ``(n, 12)``, placements (any serial chain, e.g. from a URDF), columns
  ``R00, R01, R02, R10, R11, R12, R20, R21, R22, px, py, pz`` of a constant transform ``P_i``:
  ``T_{i-1,i} = P_i RotZ(theta_i)`` (the joint axis rotated onto z).

A DH chain keeps its own arithmetic (so its numbers do not change by a rounding); the
placement form is the general one. Frames are ``(n + 1, 4, 4)``
with ``frames[0]`` the identity (frame {0}) and ``frames[i]`` frame {i} in {0}.
Joint ``i`` (1-based) turns about ``z`` of frame {i}.

All kernels compile lazily on first call and are cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Status codes of check_q.
OK = 0
NOT_FINITE = 1
OUT_OF_LIMITS = 2


# Largest |joint angle| (rad) used as it is; beyond it an angle is first reduced to [-pi, pi].
# The polynomial sincos of ._manipulability_kernels is accurate to |x| ~ 1e5 only, and reducing here also
# keeps ``q + offset`` from rounding away the offset for huge q.
ANGLE_RANGE = 1e5


@njit(cache=True, inline="always")
def reduce_angle(x):  # pragma: no cover - compiled
    """``x`` itself when |x| <= ANGLE_RANGE, else the angle in [-pi, pi] with the same sine and
    cosine, from the C library's correctly reduced sin and cos (to an ulp, for any finite x)."""
    if abs(x) <= ANGLE_RANGE:
        return x
    return math.atan2(math.sin(x), math.cos(x))


@njit(cache=True)
def check_q(Q, lower, upper, check_limits):  # pragma: no cover - compiled
    """Return (status, row, joint) of the first bad entry of ``Q`` (N, n)."""
    for k in range(Q.shape[0]):
        for j in range(Q.shape[1]):
            x = Q[k, j]
            if not np.isfinite(x):
                return NOT_FINITE, k, j
            if check_limits and (x < lower[j] or x > upper[j]):
                return OUT_OF_LIMITS, k, j
    return OK, -1, -1


# Width of the two kernel-table forms (see the module docstring).
DH_COLUMNS = 5
PLACEMENT_COLUMNS = 12


@njit(cache=True)
def frames_one(q, dh, F):  # pragma: no cover - compiled
    """Frames {0}..{n} of one configuration ``q`` (n,) into ``F`` (n+1, 4, 4).

    ``dh`` is either kernel-table form (module docstring): (n, 5) DH or (n, 12) placements.
    """
    n = dh.shape[0]
    F[0, :, :] = 0.0
    for r in range(4):
        F[0, r, r] = 1.0
    if dh.shape[1] == PLACEMENT_COLUMNS:
        _placement_frames(q, dh, F)
        return
    for i in range(n):
        ca = dh[i, 0]
        sa = dh[i, 1]
        a = dh[i, 2]
        d = dh[i, 3]
        th = reduce_angle(q[i]) + dh[i, 4]
        ct = np.cos(th)
        st = np.sin(th)
        # A_i = [[ct, -st, 0, a], [st ca, ct ca, -sa, -sa d], [st sa, ct sa, ca, ca d]]
        for r in range(3):
            p0 = F[i, r, 0]
            p1 = F[i, r, 1]
            p2 = F[i, r, 2]
            F[i + 1, r, 0] = p0 * ct + (p1 * ca + p2 * sa) * st
            F[i + 1, r, 1] = -p0 * st + (p1 * ca + p2 * sa) * ct
            F[i + 1, r, 2] = p2 * ca - p1 * sa
            F[i + 1, r, 3] = F[i, r, 3] + p0 * a + (p2 * ca - p1 * sa) * d
        F[i + 1, 3, 0] = 0.0
        F[i + 1, 3, 1] = 0.0
        F[i + 1, 3, 2] = 0.0
        F[i + 1, 3, 3] = 1.0


@njit(cache=True, inline="always")
def _placement_frames(q, P, F):  # pragma: no cover - compiled
    """Frames {1}..{n} of ``q`` for a placement table ``P`` (n, 12): F_i = F_{i-1} P_i RotZ(q_i)."""
    for i in range(P.shape[0]):
        th = reduce_angle(q[i])
        ct = np.cos(th)
        st = np.sin(th)
        for r in range(3):
            p0 = F[i, r, 0]
            p1 = F[i, r, 1]
            p2 = F[i, r, 2]
            m0 = p0 * P[i, 0] + p1 * P[i, 3] + p2 * P[i, 6]
            m1 = p0 * P[i, 1] + p1 * P[i, 4] + p2 * P[i, 7]
            F[i + 1, r, 0] = m0 * ct + m1 * st
            F[i + 1, r, 1] = m1 * ct - m0 * st
            F[i + 1, r, 2] = p0 * P[i, 2] + p1 * P[i, 5] + p2 * P[i, 8]
            F[i + 1, r, 3] = F[i, r, 3] + p0 * P[i, 9] + p1 * P[i, 10] + p2 * P[i, 11]
        F[i + 1, 3, 0] = 0.0
        F[i + 1, 3, 1] = 0.0
        F[i + 1, 3, 2] = 0.0
        F[i + 1, 3, 3] = 1.0


@njit(cache=True)
def tool_pose(Fn, tool, T):  # pragma: no cover - compiled
    """``T = Fn @ tool`` for 4x4 homogeneous transforms (last row kept exact)."""
    for r in range(3):
        for c in range(4):
            s = 0.0
            for k in range(4):
                s += Fn[r, k] * tool[k, c]
            T[r, c] = s
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True)
def jacobian_one(F, p, J):  # pragma: no cover - compiled
    """Geometric Jacobian (6, n) in {0} at point ``p``: rows [v; omega], (1.32)."""
    n = F.shape[0] - 1
    for i in range(n):
        zx = F[i + 1, 0, 2]
        zy = F[i + 1, 1, 2]
        zz = F[i + 1, 2, 2]
        rx = p[0] - F[i + 1, 0, 3]
        ry = p[1] - F[i + 1, 1, 3]
        rz = p[2] - F[i + 1, 2, 3]
        J[0, i] = zy * rz - zz * ry
        J[1, i] = zz * rx - zx * rz
        J[2, i] = zx * ry - zy * rx
        J[3, i] = zx
        J[4, i] = zy
        J[5, i] = zz


@njit(cache=True)
def hessian_one(F, J, H):  # pragma: no cover - compiled
    """H[i] = dJ/dq_i (6, n) of the geometric Jacobian ``J`` (in {0}).

    With z_i the axis of joint i and Jv_j the linear part of column j:
    for i < j: dJv_j = z_i x Jv_j, dz_j = z_i x z_j;
    for i >= j: dJv_j = z_j x Jv_i, dz_j = 0.
    """
    n = J.shape[1]
    for i in range(n):
        zix = F[i + 1, 0, 2]
        ziy = F[i + 1, 1, 2]
        ziz = F[i + 1, 2, 2]
        for j in range(n):
            zjx = F[j + 1, 0, 2]
            zjy = F[j + 1, 1, 2]
            zjz = F[j + 1, 2, 2]
            if i < j:
                vx = J[0, j]
                vy = J[1, j]
                vz = J[2, j]
                H[i, 0, j] = ziy * vz - ziz * vy
                H[i, 1, j] = ziz * vx - zix * vz
                H[i, 2, j] = zix * vy - ziy * vx
                H[i, 3, j] = ziy * zjz - ziz * zjy
                H[i, 4, j] = ziz * zjx - zix * zjz
                H[i, 5, j] = zix * zjy - ziy * zjx
            else:
                vx = J[0, i]
                vy = J[1, i]
                vz = J[2, i]
                H[i, 0, j] = zjy * vz - zjz * vy
                H[i, 1, j] = zjz * vx - zjx * vz
                H[i, 2, j] = zjx * vy - zjy * vx
                H[i, 3, j] = 0.0
                H[i, 4, j] = 0.0
                H[i, 5, j] = 0.0


@njit(cache=True)
def gram_lower(J, L, Qr):  # pragma: no cover - compiled
    """Modified Gram-Schmidt on the rows of J (m, n), m <= n: J = L Qr.

    ``L`` (m, m) is lower triangular with a non-negative diagonal and ``Qr``
    (m, n) has orthonormal rows (a zero row where J loses rank). Returns
    ``w = prod(diag(L)) = sqrt(det(J J^T))``, never negative, never NaN for
    finite J. The diagonal of L is as accurate as Householder QR's, so ``w``
    tends to 0 at a singularity to rounding level, not to sqrt(eps).
    """
    m, n = J.shape
    w = 1.0
    for k in range(m):
        for c in range(n):
            Qr[k, c] = J[k, c]
        for r in range(k):
            s = 0.0
            for c in range(n):
                s += Qr[r, c] * Qr[k, c]
            L[k, r] = s
            for c in range(n):
                Qr[k, c] -= s * Qr[r, c]
        s = 0.0
        for c in range(n):
            s += Qr[k, c] * Qr[k, c]
        nk = np.sqrt(s)
        L[k, k] = nk
        for r in range(k + 1, m):
            L[k, r] = 0.0
        inv = 1.0 / nk if nk > 0.0 else 0.0
        for c in range(n):
            Qr[k, c] *= inv
        w *= nk
    return w


@njit(cache=True)
def manipulability_many(Js, out):  # pragma: no cover - compiled
    """Yoshikawa w = sqrt(det(J J^T)) of each J in ``Js`` (N, m, n)."""
    N, m, n = Js.shape
    L = np.empty((m, m))
    Qr = np.empty((m, n))
    for k in range(N):
        out[k] = gram_lower(Js[k], L, Qr)


@njit(cache=True)
def _grad_svd(J, H, out):  # pragma: no cover - compiled
    """dw/dq by SVD: sum_k prod_{l != k} s_l * u_k^T H_i v_k (exact at singularities)."""
    m, n = J.shape
    U, s, Vt = np.linalg.svd(J)
    for i in range(H.shape[0]):
        g = 0.0
        for k in range(m):
            others = 1.0
            for l2 in range(m):
                if l2 != k:
                    others *= s[l2]
            if others == 0.0:
                continue
            t = 0.0
            for a in range(m):
                for b in range(n):
                    t += U[a, k] * H[i, a, b] * Vt[k, b]
            g += others * t
        out[i] = g


@njit(cache=True)
def manipulability_gradient_one(J, H, L, Qr, X, out):  # pragma: no cover - compiled
    """w and xi_l = dw/dq_l, thesis (3.5): xi_l = w tr(G^-1 J H_l^T), G = J J^T.

    G^-1 J is formed from the Gram-Schmidt factor (G = L L^T) by two triangular
    solves, never an explicit inverse. Within 1e-9 of rank loss the SVD form is used.
    """
    m, n = J.shape
    w = gram_lower(J, L, Qr)
    dmin = np.inf
    dmax = 0.0
    for k in range(m):
        dmin = min(dmin, L[k, k])
        dmax = max(dmax, L[k, k])
    if dmin <= 1e-9 * dmax:
        _grad_svd(J, H, out)
        return w
    # X = L^-T L^-1 J: forward solve L Y = J, then back solve L^T X = Y.
    for c in range(n):
        for r in range(m):
            s = J[r, c]
            for t in range(r):
                s -= L[r, t] * X[t, c]
            X[r, c] = s / L[r, r]
        for r in range(m - 1, -1, -1):
            s = X[r, c]
            for t in range(r + 1, m):
                s -= L[t, r] * X[t, c]
            X[r, c] = s / L[r, r]
    for i in range(H.shape[0]):
        s = 0.0
        for a in range(m):
            for b in range(n):
                s += X[a, b] * H[i, a, b]
        out[i] = w * s
    return w


@njit(cache=True)
def fk_many(Q, dh, tool, T):  # pragma: no cover - compiled
    """Tool poses T (N, 4, 4) in {0} of configurations Q (N, n)."""
    n = dh.shape[0]
    F = np.empty((n + 1, 4, 4))
    for k in range(Q.shape[0]):
        frames_one(Q[k], dh, F)
        tool_pose(F[n], tool, T[k])


@njit(cache=True)
def frames_many(Q, dh, Fs):  # pragma: no cover - compiled
    """Frames (N, n+1, 4, 4) in {0} of configurations Q (N, n)."""
    for k in range(Q.shape[0]):
        frames_one(Q[k], dh, Fs[k])


@njit(cache=True)
def jacobian_many(Q, dh, tool, T, J):  # pragma: no cover - compiled
    """Tool poses T (N, 4, 4) and base-frame Jacobians J (N, 6, n) at the tool point."""
    n = dh.shape[0]
    F = np.empty((n + 1, 4, 4))
    for k in range(Q.shape[0]):
        frames_one(Q[k], dh, F)
        tool_pose(F[n], tool, T[k])
        jacobian_one(F, T[k, :3, 3], J[k])


@njit(cache=True)
def hessian_many(Q, dh, tool, T, J, H):  # pragma: no cover - compiled
    """As jacobian_many, plus H (N, n, 6, n) with H[k, i] = dJ/dq_i."""
    n = dh.shape[0]
    F = np.empty((n + 1, 4, 4))
    for k in range(Q.shape[0]):
        frames_one(Q[k], dh, F)
        tool_pose(F[n], tool, T[k])
        jacobian_one(F, T[k, :3, 3], J[k])
        hessian_one(F, J[k], H[k])


@njit(cache=True)
def state_many(Q, dh, tool, want_grad, T, J, w, xi):  # pragma: no cover - compiled
    """Fused FK + Jacobian + w (+ the analytic gradient (3.5)) for Q (N, n)."""
    n = dh.shape[0]
    F = np.empty((n + 1, 4, 4))
    H = np.empty((n, 6, n))
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    X = np.empty((6, n))
    for k in range(Q.shape[0]):
        frames_one(Q[k], dh, F)
        tool_pose(F[n], tool, T[k])
        jacobian_one(F, T[k, :3, 3], J[k])
        if want_grad:
            hessian_one(F, J[k], H)
            w[k] = manipulability_gradient_one(J[k], H, L, Qr, X, xi[k])
        else:
            w[k] = gram_lower(J[k], L, Qr)


@njit(cache=True)
def _check_one(q, lower, upper, check_limits):  # pragma: no cover - compiled
    for j in range(q.shape[0]):
        x = q[j]
        if not np.isfinite(x):
            return NOT_FINITE, j
        if check_limits and (x < lower[j] or x > upper[j]):
            return OUT_OF_LIMITS, j
    return OK, -1


@njit(cache=True)
def state_one(q, dh, tool, lower, upper, check_limits, want_grad):  # pragma: no cover - compiled
    """Validate one configuration and return (status, joint, T, J, w, xi) in one call."""
    n = dh.shape[0]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    xi = np.zeros(n)
    status, j = _check_one(q, lower, upper, check_limits)
    if status != OK:
        return status, j, T, J, 0.0, xi
    F = np.empty((n + 1, 4, 4))
    frames_one(q, dh, F)
    tool_pose(F[n], tool, T)
    jacobian_one(F, T[:3, 3], J)
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    if want_grad:
        H = np.empty((n, 6, n))
        X = np.empty((6, n))
        hessian_one(F, J, H)
        w = manipulability_gradient_one(J, H, L, Qr, X, xi)
    else:
        w = gram_lower(J, L, Qr)
    return OK, -1, T, J, w, xi


@njit(cache=True)
def jacobian_single(q, dh, tool, lower, upper, check_limits):  # pragma: no cover - compiled
    """Validate one configuration and return (status, joint, T, J) in one call."""
    n = dh.shape[0]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    status, j = _check_one(q, lower, upper, check_limits)
    if status != OK:
        return status, j, T, J
    F = np.empty((n + 1, 4, 4))
    frames_one(q, dh, F)
    tool_pose(F[n], tool, T)
    jacobian_one(F, T[:3, 3], J)
    return OK, -1, T, J


@njit(cache=True)
def manipulability_single(J):  # pragma: no cover - compiled
    """(finite, w) of one Jacobian (m, n): validation and w in one call."""
    m, n = J.shape
    for a in range(m):
        for b in range(n):
            if not np.isfinite(J[a, b]):
                return False, 0.0
    L = np.empty((m, m))
    Qr = np.empty((m, n))
    return True, gram_lower(J, L, Qr)
