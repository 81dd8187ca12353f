"""Compiled pieces of the QP and Maciejewski-Klein resolvers, from the closed-form step's kernels.

:func:`step_terms` evaluates, at q, what every resolver shares: the task Jacobian and velocity
(4.3), the objective gradient, the manipulability gradient (if asked) and the joint box of the
limits (:func:`~._step.joint_box`). :func:`mk_step` is the Maciejewski-Klein step (1985): (3.3)
plus the avoidance term along ``N g`` of the closest pair, saturated like the closed form;
:func:`mk_pairs_step` is the whole Maciejewski-Klein step on a ``ProximityModel``'s rows (the
closest active pair, its activation, then :func:`mk_step` or the closed form).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from baxter_redundancy import _numba_cache
from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.resolvers import _linalg, _step
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._linalg import project_null, reorthonormalise
from baxter_redundancy.control.resolvers._step import (
    closed_form_step,
    finish,
    joint_box,
    prologue,
    saturate,
    task_factors,
    task_solve,
)
from baxter_redundancy.geometry import _distance_kernels as _dk
from baxter_redundancy.geometry import capsules as _capsules
from baxter_redundancy.kinematics import _kernels, _so3
from baxter_redundancy.kinematics._kernels import (
    hessian_one,
    manipulability_gradient_one,
)

_numba_cache.drop_stale(__file__, _kernels, _so3, _linalg, _step, _pair_kernels, _dk, _capsules)


@njit(cache=True)
def step_terms(q, ref, P, want_gw, J, rdot, xi, gw, lo, hi, diag):  # pragma: no cover - compiled
    """The shared terms at q (n,) for the reference ref (18,), parameters P (a StepData).

    Writes J (6, n) (rows ``[v; omega]``, the first m used), rdot (6,) = rdot_M of (4.3), xi (n,)
    the objective gradient (weights of P, without k1), gw (n,) the manipulability gradient when
    ``want_gw``, the joint box lo, hi (n,), and diag (4,) = (w, p, |e_p|, |e_o|).
    """
    n = q.shape[0]
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    X = np.empty((6, n))
    p = np.empty(3)
    phi = np.empty(3)
    w, pval, ep2, eo = prologue(q, ref, P, F, T, J, L, Qr, X, gw, xi, p, phi, rdot[: P.m])
    if want_gw and P.c_manip == 0.0:  # (task_velocity, above, reads none of what this writes)
        H = np.empty((n, 6, n))
        hessian_one(F, J, H)
        manipulability_gradient_one(J, H, L, Qr, X, gw)
    joint_box(P, q, lo, hi)
    diag[0] = w
    diag[1] = pval
    diag[2] = np.sqrt(ep2)
    diag[3] = np.sqrt(eo)


@njit(cache=True)
def mk_step(q, ref, P, g, coef, out):  # pragma: no cover - compiled
    """One Maciejewski-Klein step; writes ``out`` (n + N_DIAG,) as the closed-form step does.

    ``qdot = J+ rdot_M + a_h (g^T N)+ (v_o - g^T J+ rdot_M) + k1 [N - (g^T N)+ (g^T N)] xi``
    (Maciejewski & Klein 1985, eq. (10) with the closest point's Jacobian row ``g^T = dd/dq``;
    the pseudo-inverse of the row damped by ``lam_o``), then the joint box by saturation in
    the null space (:func:`~._step.saturate` with ``pullback``).

    Args:
        g: dd/dq (n,) of the closest pair (m/rad).
        coef: (3,) = (a_h activation in [0, 1], v_o - ddt: the wanted rate of the pair's
            distance from the arm's own motion (m/s), lam_o^2 (m^2/rad^2)).
    """
    n = q.shape[0]
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    L = np.empty((6, 6))
    Qr = np.empty((6, n))
    X = np.empty((6, n))
    xi = np.empty(n)
    gg = np.empty(n)
    qdot = np.empty(n)
    nul = np.empty(n)
    ng = np.empty(n)
    lo = np.empty(n)
    hi = np.empty(n)
    cmd = np.empty(n)
    p = np.empty(3)
    phi = np.empty(3)
    rdot6 = np.empty(6)
    y6 = np.empty(6)
    rdot = rdot6[: P.m]
    w, pval, ep2, eo = prologue(q, ref, P, F, T, J, L, Qr, X, gg, xi, p, phi, rdot)
    Jm, Lm, Qm = task_factors(P, J, L, Qr)
    lam, sing = task_solve(P, Jm, Lm, Qm, rdot, y6, qdot)
    reorthonormalise(Qm, Lm, P.rcond)
    project_null(Qm, g, ng)  # N g
    gng = 0.0
    gq = 0.0
    gxi = 0.0
    for c in range(n):
        gng += g[c] * ng[c]
        gq += g[c] * qdot[c]
    project_null(Qm, xi, nul)  # N xi
    for c in range(n):
        gxi += ng[c] * xi[c]
    a_h = coef[0]
    den = gng + coef[2]
    corr = a_h * (coef[1] - gq) / den if den > 0.0 else 0.0
    hom = a_h * gxi / den if den > 0.0 else 0.0  # remove the part of N xi along N g (a_h = 1: all)
    k1 = P.k1
    for c in range(n):
        nul[c] -= hom * ng[c]
    for c in range(n):  # the objective's motion alone within every joint's speed cap
        a = abs(nul[c]) * k1
        if a > P.vmax[c]:
            k1 = P.vmax[c] / abs(nul[c])
    for c in range(n):
        nul[c] = k1 * nul[c] + corr * ng[c]
    finite = True
    for c in range(n):
        if not (np.isfinite(nul[c]) and np.isfinite(qdot[c])):
            finite = False
    joint_box(P, q, lo, hi)
    scale = 0.0
    nclamp = 0
    if finite:
        scale, nclamp, lam1, sing1, fallback, beta = saturate(
            P, Jm, rdot, qdot, nul, lo, hi, lam, cmd, True, True
        )
        k1 *= beta
        if sing1 > 0.0:
            sing = 1.0
            lam = lam1
    else:
        fallback = 1.0
        for c in range(n):
            cmd[c] = 0.0
    finish(P, cmd, lo, hi, out, w, pval, k1, scale, ep2, eo, lam, sing, nclamp, fallback)


@njit(cache=True)
def qp_setup(q, ref, P, cfg, W, want_gw, J, rdot, xi, gw, H, f, lo, hi, diag):  # pragma: no cover - compiled
    """The QP's cost at q: ``H = diag(W) + rho J^T J`` (n, n), ``f = -(W k1 xi + c_m J_m + rho J^T v)``.

    ``cfg`` (3,) = (rho, k1, c_m); the other arrays as :func:`step_terms` (which runs first).
    """
    step_terms(q, ref, P, want_gw, J, rdot, xi, gw, lo, hi, diag)
    n = q.shape[0]
    m = P.m
    rho = cfg[0]
    k1 = cfg[1]
    cm = cfg[2]
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for r in range(m):
                s += J[r, a] * J[r, b]
            H[a, b] = rho * s
            H[b, a] = rho * s
        H[a, a] += W[a]
        s = 0.0
        for r in range(m):
            s += J[r, a] * rdot[r]
        f[a] = -(W[a] * k1 * xi[a] + rho * s)
        if want_gw:
            f[a] -= cm * gw[a]


@njit(cache=True)
def qp_finish(x, G, h, lo, hi, tol, P, J, rdot, out):  # pragma: no cover - compiled
    """Check a QP solution x (n,) and write it to out; returns False (out untouched) if it is not
    finite, leaves the box by more than ``tol`` or misses a row ``G x <= h`` by more than
    ``tol max(1, |h|)``. Otherwise x is clipped into the box, becomes ``P.prev``, and the slots
    SCALE, CLAMPED, ACCEL (FALLBACK = 0) are written.
    """
    n = x.shape[0]
    for c in range(n):
        if not (np.isfinite(x[c]) and x[c] >= lo[c] - tol and x[c] <= hi[c] + tol):
            return False
    for r in range(G.shape[0]):
        s = 0.0
        for c in range(n):
            s += G[r, c] * x[c]
        if not s <= h[r] + tol * max(1.0, abs(h[r])):
            return False
    accel = 0.0
    nclamp = 0
    prev = P.prev
    for c in range(n):
        v = min(max(x[c], lo[c]), hi[c])
        if v <= lo[c] or v >= hi[c]:
            nclamp += 1
        if abs(v - prev[c]) >= P.amax[c] * P.dt * (1.0 - 1e-9):
            accel = 1.0
        out[c] = v
        prev[c] = v
    m = P.m
    vv = 0.0
    rv = 0.0
    for r in range(m):
        s = 0.0
        for c in range(n):
            s += J[r, c] * out[c]
        rv += s * rdot[r]
        vv += rdot[r] * rdot[r]
    out[n + B.SCALE] = min(1.0, max(0.0, rv / vv)) if vv > 0.0 else 1.0
    out[n + B.CLAMPED] = nclamp
    out[n + B.ACCEL] = accel
    out[n + B.FALLBACK] = 0.0
    out[n + B.SING] = 0.0
    return True


@njit(cache=True, inline="always")
def activation(d, d_i, d_s):  # pragma: no cover - compiled
    """a_h in [0, 1]: 1 at d <= d_s, 0 at d >= d_i, a raised cosine between (Maciejewski & Klein)."""
    if d <= d_s:
        return 1.0
    if d >= d_i:
        return 0.0
    return 0.5 * (1.0 + np.cos(np.pi * (d - d_s) / (d_i - d_s)))


@njit(cache=True)
def mk_pairs_step(q, ref, P, D, t, out):  # pragma: no cover - compiled
    """The Maciejewski-Klein step on a proximity model's rows; writes ``out`` as :func:`mk_step`.

    The closest active pair over the dampers (:func:`~baxter_redundancy.control._pair_kernels.closest_active`
    with ``D.table`` (D, N_KINDS + 3) = kind mask, d_i, d_s, xi, of the :class:`~._pair_kernels.PairsData` D),
    its activation a_h; with ``a_h > 0`` and a finite gradient and rate, :func:`mk_step` with
    ``coef = (a_h, xi - ddt, lam_o^2)``, else the closed form (3.3). ``out[n + CLEARANCE]`` is the
    smallest d over the dampers' kinds; ``D.work[10:]`` keeps ``closest_active``'s results (each
    damper's clearance from index 14).

    Returns:
        The model's row count, or the proximity kernel's negative code (``out`` untouched).
    """
    o = D.other
    w = D.work
    g = w[0:7]
    coef = w[7:10]
    res = w[10:]
    table = D.table
    _pair_kernels.closest_active(
        q, D.static, t, o[14] != 0.0, o[0:7], o[7:14], D.influence, D.rows, D.key, table, g, res
    )
    c = int(res[0])
    if c < 0:
        return c
    n = q.shape[0]
    nd = table.shape[0]
    nk = _pair_kernels.N_KINDS
    j = int(res[1])
    a_h = 0.0
    if j >= 0:
        a_h = activation(res[2], table[j, nk], table[j, nk + 1])
    ok = a_h > 0.0 and np.isfinite(res[3])
    if ok:
        for col in range(n):
            if not np.isfinite(g[col]):
                ok = False
    if ok:
        coef[0] = a_h
        coef[1] = table[j, nk + 2] - res[3]
        coef[2] = D.lam_o2
        mk_step(q, ref, P, g, coef, out)
    else:
        closed_form_step(q, ref, P, out)
    clear = np.inf
    for k in range(nd):
        if res[4 + k] < clear:
            clear = res[4 + k]
    out[n + B.CLEARANCE] = clear
    return c


@njit(cache=True)
def clearance_step(q, ref, P, D, k, weight, out):  # pragma: no cover - compiled
    """The closed-form step (3.3) with a clearance objective on a proximity model's rows as its Python
    part: ``P.xi_extra`` = ``weight`` times the soft-min's gradient and value
    (:func:`~baxter_redundancy.control._pair_kernels.soft_min_add` on the
    :class:`~._pair_kernels.PairsData` D, whose first half :meth:`Clearance.prepare` ran), then
    :func:`~._step.closed_form_step`."""
    xe = P.xi_extra
    for c in range(xe.shape[0]):
        xe[c] = 0.0
    _pair_kernels.soft_min_add(k, D, weight, xe)
    closed_form_step(q, ref, P, out)
