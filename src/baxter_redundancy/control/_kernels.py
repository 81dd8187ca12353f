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
The exact method ('pinv') degrades the same way: its fast branch runs only while the
lower bound ``1 / ||L^-1||_F`` of ``s_min`` is at least ``eps``; below, the SVD branch
applies the same adaptive damping, which is 0 at ``s_min = eps`` and grows smoothly to
``lambda_max`` at ``s_min = 0`` (no abrupt switch between branches).

Joint constraints. Each joint's command is kept in a box ``[lo_j, hi_j]``: the speed
limit, the acceleration bound ``|qdot - qdot_prev| <= a_max dt`` and the joint limits
with braking (a joint moving towards a limit must be able to stop before it with the
deceleration ``a_max``: ``v dt + v^2 / (2 a_max) <= room``). The box is enforced by
saturation in the null space (Flacco, Khatib and De Luca 2012, "SNS"): the task velocity
is scaled by the largest ``s`` in [0, 1] that fits; if ``s < 1``, the most critical
joint is clamped at its bound, its column removed, and the task is resolved again with
the others (at most n times). The best scaled solution is kept; the task direction
``J qdot = s rdot`` is preserved whenever a solution exists, otherwise the command is
clamped joint by joint (flagged in the diagnostics).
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
SNS_ALWAYS = 16  # 1.0: run sns even where the unclamped command fits every box (a reference for tests)
HEADER = 17
# then six blocks of n: lower, upper, velocity limits, theta_r, diag(H2), acceleration limits

# ---- diagnostics layout of ``out`` after the n joint velocities ----------------------
D_W = 0  # manipulability w (6D) at q
D_P = 1  # objective value p(q)
D_K1 = 2  # k1 used (after the bound (3.4))
D_SCALE = 3  # task scale s in [0, 1]: J qdot = s rdot (1: the task velocity is realised)
D_EP = 4  # |position error| (m)
D_EO = 5  # |orientation error| (rad)
D_LAM = 6  # damping lambda used
D_SING = 7  # 1.0 if the SVD (near-singular or DLS) branch ran
D_CLAMPED = 8  # number of joints clamped at a bound of their box (saturation in the null space)
D_FALLBACK = 9  # 1.0 if the task direction could not be kept (infeasible within the joint boxes)
D_ACCEL = 10  # 1.0 if the acceleration bound limited a joint (the command lags the resolved one)
N_DIAG = 11


def cfg_size(n: int) -> int:
    """Length of the ``cfg`` array for an n-joint chain."""
    return HEADER + 6 * n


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
def svd_solve2(J, r1, r2, lam_max, eps, rcond, o1, o2):  # pragma: no cover - compiled
    """o1 = J+_lambda r1 and o2 = J+_lambda r2 from one SVD of J (m, n), as :func:`svd_solve`.

    Returns (lambda, s_min, s_max).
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
        o1[c] = 0.0
        o2[c] = 0.0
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


@njit(cache=True)
def joint_box(q, qd_prev, cfg, lo, hi):  # pragma: no cover - compiled
    """The admissible command box [lo, hi] (n,) of each joint for the next dt.

    Speed limit, joint limits with braking (``v dt + v^2 / (2 a) <= room``, so that a
    joint can still stop before its limit with the deceleration ``a``) and the
    acceleration bound ``|v - qd_prev| <= a dt``. Where the acceleration bound and the
    others cannot both hold (only from an inconsistent previous command), the speed and
    joint limits win. Returns the number of such conflicts.
    """
    n = q.shape[0]
    o_lo = HEADER
    o_up = HEADER + n
    o_vm = HEADER + 2 * n
    o_am = HEADER + 5 * n
    dt = cfg[DT]
    margin = cfg[MARGIN]
    conflicts = 0
    for c in range(n):
        vm = cfg[o_vm + c]
        a = cfg[o_am + c]
        room_u = cfg[o_up + c] - margin - q[c]
        room_l = q[c] - (cfg[o_lo + c] + margin)
        # largest v >= 0 with v dt + v^2 / (2 a) <= room (stable form; a = inf gives room / dt)
        vu = 2.0 * room_u / (dt + np.sqrt(dt * dt + 2.0 * room_u / a)) if room_u > 0.0 else 0.0
        vl = 2.0 * room_l / (dt + np.sqrt(dt * dt + 2.0 * room_l / a)) if room_l > 0.0 else 0.0
        hp = min(vm, vu)
        lp = -min(vm, vl)
        da = a * dt
        ha = qd_prev[c] + da
        la = qd_prev[c] - da
        if la > hp:
            lo[c] = hp
            hi[c] = hp
            conflicts += 1
        elif ha < lp:
            lo[c] = lp
            hi[c] = lp
            conflicts += 1
        else:
            lo[c] = max(lp, la)
            hi[c] = min(hp, ha)
    return conflicts


@njit(cache=True)
def sns(Jm, rdot, a0, qN, lo, hi, lam0, lam_max, eps, rcond, cmd):  # pragma: no cover - compiled
    """Saturation in the null space: the command ``b + s a`` within [lo, hi] with the largest s.

    ``a0`` (n,) is J+ rdot, ``qN`` (n,) the null-space motion (J qN = 0; modified: clamped
    joints get their bound). Returns ``(s, clamped, lam, svd_ran, partial)``; s < 0: no
    solution fits (cmd then holds the last unscaled ``b + a``); partial: a reduced problem
    lost rank and was solved in the damped least-squares sense (J qdot != s rdot).
    """
    m, n = Jm.shape
    av = a0.copy()
    bv = qN.copy()
    cv = np.empty(n)
    free = np.ones(n, dtype=np.bool_)
    Jw = np.empty((m, n))
    rhs = np.empty(m)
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
            # the reduced problem is damped only where the full one is (lam0 > 0);
            # otherwise exact, and SNS stops where the clamped columns cost the task rank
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
            lam = lam_it
            sing = 1.0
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


@njit(cache=True)
def control_step(q, dh, tool, ref, cfg, xi_extra, qd_prev, out):  # pragma: no cover - compiled
    """One control step of (3.3) with the error feedback (4.3); writes ``out``.

    Args:
        q: joint angles (n,) (rad).
        dh, tool: the chain's kernel table (n, 5) and T_flange_tool (4, 4).
        ref: desired tool state in {0}, (18,): p* (3, m), R* (9, row-major),
            v* (3, m/s), omega* (3, rad/s).
        cfg: parameters, layout in the module constants.
        xi_extra: an extra objective gradient (n,), weighted by cfg[C_EXTRA].
        qd_prev: the previous command (n,) (rad/s), the reference of the acceleration
            bound; overwritten with this step's command.
        out: (n + N_DIAG,): the joint-velocity command qdot (rad/s) then diagnostics.
    """
    n = q.shape[0]
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    X = np.empty((6, n))
    vec = np.empty(7 * n + 18)  # the small vectors of the step, views of one allocation
    xi = vec[0:n]
    g = vec[n : 2 * n]
    qdot = vec[2 * n : 3 * n]
    nul = vec[3 * n : 4 * n]
    lo = vec[4 * n : 5 * n]
    hi = vec[5 * n : 6 * n]
    cmd = vec[6 * n : 7 * n]
    p = vec[7 * n : 7 * n + 3]
    phi = vec[7 * n + 3 : 7 * n + 6]
    rdot6 = vec[7 * n + 6 : 7 * n + 12]
    y6 = vec[7 * n + 12 : 7 * n + 18]
    for c in range(n):
        xi[c] = 0.0
    frames_one(q, dh, F)
    tool_pose(F[n], tool, T)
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
    rdot = rdot6[:m]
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

    # ---- J+ rdot, smooth near singular directions ----------------------------------
    rcond = cfg[RCOND]
    eps = cfg[EPS]
    lam_max = cfg[LAM_MAX]
    lam = 0.0
    sing = 0.0
    fast = cfg[METHOD] != 1.0
    if fast:
        # Linv = L^-1 (lower triangular); 1 / ||L^-1||_F <= s_min(J) <= sqrt(m) / ||L^-1||_F
        Linv = np.zeros((m, m))
        fro = 0.0
        for col in range(m):
            for r in range(col, m):
                s = 1.0 if r == col else 0.0
                for t in range(col, r):
                    s -= Lm[r, t] * Linv[t, col]
                if Lm[r, r] > 0.0:
                    s /= Lm[r, r]
                else:
                    s = np.inf
                Linv[r, col] = s
                fro += s * s
        fast = np.isfinite(fro) and fro * eps * eps <= 1.0  # s_min >= eps: the exact J+, no damping
    if fast:
        # J+ rdot = Qr^T L^-1 rdot
        y = y6[:m]
        for r in range(m):
            s = 0.0
            for t in range(r + 1):
                s += Linv[r, t] * rdot[t]
            y[r] = s
        for c in range(n):
            s = 0.0
            for r in range(m):
                s += Qm[r, c] * y[r]
            qdot[c] = s
    else:
        lam, _ = svd_solve(Jm, rdot, lam_max, eps, rcond, qdot)
        sing = 1.0
    # ---- null-space term (I - J+ J) k1 xi, with the bound (3.4) -------------------
    reorthonormalise(Qm, Lm, rcond)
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
    # realisable: the null-space motion alone stays within every joint's speed limit
    for c in range(n):
        a = abs(nul[c]) * k1
        if a > cfg[o_vm + c]:
            k1 = cfg[o_vm + c] / abs(nul[c])
    finite = True
    for c in range(n):
        nul[c] *= k1
        if not (np.isfinite(nul[c]) and np.isfinite(qdot[c])):
            finite = False
    # ---- joint boxes and saturation in the null space (SNS) -------------------------
    joint_box(q, qd_prev, cfg, lo, hi)
    scale = 0.0
    nclamp = 0
    fallback = 0.0
    if finite:
        # task first: the null motion is scaled (uniformly, beta in [0, 1]) into the room
        # the task part leaves in each box that holds the task part
        beta = 1.0
        for c in range(n):
            tc = qdot[c]
            if lo[c] <= tc <= hi[c]:
                if nul[c] > 0.0 and tc + nul[c] * beta > hi[c]:
                    beta = (hi[c] - tc) / nul[c]
                elif nul[c] < 0.0 and tc + nul[c] * beta < lo[c]:
                    beta = (lo[c] - tc) / nul[c]
        for c in range(n):
            nul[c] *= beta
        k1 *= beta
        if cfg[SNS_ALWAYS] == 0.0 and fits_unscaled(qdot, nul, lo, hi):  # common case: nothing clamped
            for c in range(n):
                cmd[c] = nul[c] + qdot[c]
            best_s, nclamp, lam1, sing1, partial = 1.0, 0, lam, 0.0, 0.0
        else:
            best_s, nclamp, lam1, sing1, partial = sns(
                Jm, rdot, qdot, nul, lo, hi, lam, lam_max, eps, rcond, cmd
            )
        if best_s < 0.0:  # no room for the null motion: the task alone
            k1 = 0.0
            for c in range(n):
                nul[c] = 0.0
            best_s, nclamp, lam1, sing1, partial = sns(
                Jm, rdot, qdot, nul, lo, hi, lam, lam_max, eps, rcond, cmd
            )
        if sing1 > 0.0:
            sing = 1.0
            lam = lam1
        if best_s >= 0.0:
            scale = best_s
            fallback = partial
        else:  # no scaled solution fits: clamp joint by joint (below)
            fallback = 1.0
            nclamp = 0
    else:
        fallback = 1.0
        for c in range(n):
            cmd[c] = 0.0  # brake as hard as allowed
    o_am = HEADER + 5 * n
    dt = cfg[DT]
    accel = 0.0
    for c in range(n):
        x = min(max(cmd[c], lo[c]), hi[c])
        if abs(x - qd_prev[c]) >= cfg[o_am + c] * dt * (1.0 - 1e-9):
            accel = 1.0
        out[c] = x
        qd_prev[c] = x
    out[n + D_W] = w
    out[n + D_P] = pval
    out[n + D_K1] = k1
    out[n + D_SCALE] = scale
    out[n + D_EP] = np.sqrt(ep2)
    out[n + D_EO] = np.sqrt(eo)
    out[n + D_LAM] = lam
    out[n + D_SING] = sing
    out[n + D_CLAMPED] = nclamp
    out[n + D_FALLBACK] = fallback
    out[n + D_ACCEL] = accel
