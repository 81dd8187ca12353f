"""Numba kernels of the controller: the fused control step.

The kinematics (frames, tool pose, Jacobian, Hessian, Gram factor, the analytic
gradient (3.5)) come from :mod:`baxter_redundancy.kinematics._kernels`; this module
only adds the resolution of redundancy on top, thesis (3.3), (3.4), (4.2), (4.3).

The step kernel takes its parameters packed in one float array ``cfg`` (layout
below) so that a call from Python passes few arguments. All kernels compile lazily
and are cached on disk.

Pseudo-inverse. With the Gram-Schmidt factor ``J = L Qr`` (``L`` lower triangular,
``Qr`` orthonormal rows, :func:`gram_lower`), ``J+ = Qr^T L^-1`` and the
null-space projector is ``I - J+ J = I - Qr^T Qr``: two triangular/orthogonal
operations, no inverse of ``J J^T``. When ``min diag(L) < rcond * max diag(L)``
(near rank loss) the task part is computed from the SVD with singular values below
``rcond * s_max`` truncated. The damped-least-squares method uses the SVD too:
``J+_lambda = sum_k s_k / (s_k^2 + lambda^2) v_k u_k^T`` with the adaptive damping
``lambda^2 = (1 - (s_min / eps)^2) lambda_max^2`` when ``s_min < eps`` (else 0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from baxter_redundancy import _numba_cache
from baxter_redundancy.kinematics import _kernels, _so3
from baxter_redundancy.kinematics._kernels import (
    frames_one,
    gram_lower,
    hessian_one,
    jacobian_one,
    manipulability_gradient_one,
    tool_pose,
)
from baxter_redundancy.kinematics._so3 import so3_log

_numba_cache.drop_stale(__file__, _kernels, _so3)

# ---- cfg layout -------------------------------------------------------------------
DT = 0  # control period (s): the command is held for dt
KP = 1  # position error gain h1 (1/s), (4.3)
KO = 2  # orientation error gain h1 (1/s), (4.3)
K1 = 3  # null-space gain k1, (3.3)
K3 = 4  # k3 of the gain bound (3.4), 0 <= k3 <= 1
QDH = 5  # qdot_H of (3.4) (rad/s); <= 0 switches the bound off
METHOD = 6  # 0: exact pseudo-inverse, 1: damped least squares (adaptive)
LAM_MAX = 7  # lambda_max of the adaptive damping
EPS = 8  # singular-value threshold of the adaptive damping
TASK_M = 9  # 6: pose task, 3: position task
C_MANIP = 10  # weight of the manipulability objective (3.5)
C_POSTURE = 11  # weight of the taught-posture objective (4.1)-(4.2)
C_LIMITS = 12  # weight of the joint-limit objective
C_EXTRA = 13  # weight of an extra gradient given by the caller
MARGIN = 14  # keep commands this far (rad) inside the joint limits
RCOND = 15  # relative rank threshold of the pseudo-inverse
HEADER = 16
# then five blocks of n: lower, upper, velocity limits, theta_r, diag(H2)

# ---- diagnostics layout of ``out`` after the n joint velocities ----------------------
D_W = 0  # manipulability w (6D) at q
D_P = 1  # objective value p(q)
D_K1 = 2  # k1 used (after the bound (3.4))
D_SCALE = 3  # uniform scale applied (speed and joint-limit scaling), in [0, 1]
D_EP = 4  # |position error| (m)
D_EO = 5  # |orientation error| (rad)
D_LAM = 6  # damping lambda used
D_SING = 7  # 1.0 if the SVD (near-singular or DLS) branch ran
N_DIAG = 8


def cfg_size(n: int) -> int:
    """Length of the ``cfg`` array for an n-joint chain."""
    return HEADER + 5 * n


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
    lam2 = 0.0
    if lam_max > 0.0 and smin < eps:
        r = smin / eps
        lam2 = (1.0 - r * r) * lam_max * lam_max
    for c in range(n):
        out[c] = 0.0
    for k in range(m):
        sk = s[k]
        if lam2 > 0.0:
            g = sk / (sk * sk + lam2)
        elif sk > rcond * smax and sk > 0.0:
            g = 1.0 / sk
        else:
            g = 0.0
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
def control_step(q, dh, tool, ref, cfg, xi_extra, out):  # pragma: no cover - compiled
    """One control step of (3.3) with the error feedback (4.3); writes ``out``.

    Args:
        q: joint angles (n,) (rad).
        dh, tool: the chain's kernel table (n, 5) and T_flange_tool (4, 4).
        ref: desired tool state in {0}, (18,): p* (3, m), R* (9, row-major),
            v* (3, m/s), omega* (3, rad/s).
        cfg: parameters, layout in the module constants.
        xi_extra: an extra objective gradient (n,), weighted by cfg[C_EXTRA].
        out: (n + N_DIAG,): the joint-velocity command qdot (rad/s) then diagnostics.
    """
    n = q.shape[0]
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    X = np.empty((6, n))
    xi = np.zeros(n)
    frames_one(q, dh, F)
    tool_pose(F[n], tool, T)
    p = np.empty(3)
    for r in range(3):
        p[r] = T[r, 3]
    jacobian_one(F, p, J)
    o_lo = HEADER
    o_up = HEADER + n
    o_vm = HEADER + 2 * n
    o_th = HEADER + 3 * n
    o_h2 = HEADER + 4 * n

    # ---- secondary objective: xi = dp/dq and p(q) -----------------------------------
    pval = 0.0
    c_manip = cfg[C_MANIP]
    if c_manip != 0.0:
        H = np.empty((n, 6, n))
        g = np.empty(n)
        hessian_one(F, J, H)
        w = manipulability_gradient_one(J, H, L, Qr, X, g)
        for c in range(n):
            xi[c] += c_manip * g[c]
        pval += c_manip * w
    else:
        w = gram_lower(J, L, Qr)
    c_post = cfg[C_POSTURE]
    if c_post != 0.0:  # p = -1/2 (q - q_r)^T H2 (q - q_r), xi = -H2 (q - q_r)   (4.1)-(4.2)
        for c in range(n):
            e = q[c] - cfg[o_th + c]
            xi[c] -= c_post * cfg[o_h2 + c] * e
            pval -= 0.5 * c_post * cfg[o_h2 + c] * e * e
    c_lim = cfg[C_LIMITS]
    if c_lim != 0.0:  # p = -1/(2n) sum ((q - mid) / range)^2
        for c in range(n):
            mid = 0.5 * (cfg[o_lo + c] + cfg[o_up + c])
            rng = cfg[o_up + c] - cfg[o_lo + c]
            e = (q[c] - mid) / rng
            xi[c] -= c_lim * e / (n * rng)
            pval -= 0.5 * c_lim * e * e / n
    c_x = cfg[C_EXTRA]
    if c_x != 0.0:
        for c in range(n):
            xi[c] += c_x * xi_extra[c]

    # ---- task velocity with error feedback (4.3) ---------------------------------
    m = int(cfg[TASK_M])
    rdot = np.empty(m)
    ep2 = 0.0
    kp = cfg[KP]
    for r in range(3):
        e = ref[r] - p[r]
        ep2 += e * e
        rdot[r] = ref[12 + r] + kp * e
    eo = 0.0
    if m == 6:
        # orientation error: log(R* R^T) in {0}
        Re = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                s = 0.0
                for k in range(3):
                    s += ref[3 + 3 * r + k] * T[c, k]
                Re[r, c] = s
        phi = np.empty(3)
        so3_log(Re, phi)
        ko = cfg[KO]
        for r in range(3):
            rdot[3 + r] = ref[15 + r] + ko * phi[r]
            eo += phi[r] * phi[r]
        Lm = L
        Qm = Qr
        Jm = J
    else:
        Jm = np.ascontiguousarray(J[:3, :])
        Lm = np.empty((3, 3))
        Qm = np.empty((3, n))
        gram_lower(Jm, Lm, Qm)

    # ---- J+ rdot, robust --------------------------------------------------------
    rcond = cfg[RCOND]
    qdot = np.empty(n)
    lam = 0.0
    sing = 0.0
    dmin = np.inf
    dmax = 0.0
    for k in range(m):
        dmin = min(dmin, Lm[k, k])
        dmax = max(dmax, Lm[k, k])
    if cfg[METHOD] == 1.0 or not (dmin > rcond * dmax):
        lam_max = cfg[LAM_MAX] if cfg[METHOD] == 1.0 else 0.0
        lam, _ = svd_solve(Jm, rdot, lam_max, cfg[EPS], rcond, qdot)
        sing = 1.0
    else:
        # J+ rdot = Qr^T L^-1 rdot (forward substitution)
        y = np.empty(m)
        for r in range(m):
            s = rdot[r]
            for t in range(r):
                s -= Lm[r, t] * y[t]
            y[r] = s / Lm[r, r]
        for c in range(n):
            s = 0.0
            for r in range(m):
                s += Qm[r, c] * y[r]
            qdot[c] = s
    # ---- null-space term (I - J+ J) k1 xi, with the bound (3.4) -------------------
    reorthonormalise(Qm, Lm, rcond)
    nul = np.empty(n)
    project_null(Qm, xi, nul)
    k1 = cfg[K1]
    qdh = cfg[QDH]
    if qdh > 0.0:
        s = 0.0
        for c in range(n):
            s += xi[c] * nul[c]  # xi^T N xi
        if s > 0.0:
            kb = cfg[K3] * qdh / np.sqrt(s)
            if kb < k1:
                k1 = kb
    for c in range(n):
        qdot[c] += k1 * nul[c]
    # ---- uniform scaling: speed limits, then joint limits within the step ----------
    scale = 1.0
    finite = True
    for c in range(n):
        a = abs(qdot[c])
        if not np.isfinite(a):
            finite = False
        elif a * scale > cfg[o_vm + c]:
            scale = cfg[o_vm + c] / a
    dt = cfg[DT]
    margin = cfg[MARGIN]
    if finite and dt > 0.0:
        for c in range(n):
            v = qdot[c] * scale * dt
            if v > 0.0:
                room = cfg[o_up + c] - margin - q[c]
                if v > room:
                    scale *= max(0.0, room) / v
            elif v < 0.0:
                room = q[c] - (cfg[o_lo + c] + margin)
                if -v > room:
                    scale *= max(0.0, room) / (-v)
    if not finite:
        scale = 0.0
    for c in range(n):
        out[c] = qdot[c] * scale if finite else 0.0
    out[n + D_W] = w
    out[n + D_P] = pval
    out[n + D_K1] = k1
    out[n + D_SCALE] = scale
    out[n + D_EP] = np.sqrt(ep2)
    out[n + D_EO] = np.sqrt(eo)
    out[n + D_LAM] = lam
    out[n + D_SING] = sing
