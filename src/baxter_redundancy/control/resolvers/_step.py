"""The compiled closed-form step (3.3): typed parameters and small kernels.

:class:`StepParams` is a NamedTuple of floats and arrays, the parameters as Python sees them;
:func:`pack` copies its fields once into a :class:`StepData`, a numba structref with the same typed
fields (the arrays shared, not copied), which the step takes: one pointer to unbox per call, where
unboxing the NamedTuple's 32 fields cost about 0.9 us of a 3.6 us step. :func:`closed_form_step`
runs, in order, :func:`prologue` (the chain, the Jacobian, :func:`objective_gradient` and
:func:`task_velocity`: error feedback (4.3); the Maciejewski-Klein and QP kernels start with it
too), :func:`task_factors`, :func:`task_solve` (J+ rdot, robust), :func:`null_motion` ((I - J+ J)
k1 xi with the bound (3.4)), :func:`joint_box` (the limits' boxes) and :func:`saturate` (saturation
in the null space). The maths of each piece is described in :mod:`._linalg` (the small shared
kernels); the tests compare the whole step with a numpy reference (``tests/_reference_step.py``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.experimental import structref

from baxter_redundancy import _numba_cache
from baxter_redundancy.control._structref import StructRefOf, define
from baxter_redundancy.control.resolvers import _linalg
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._linalg import (
    fits_unscaled,
    lower_inverse,
    project_null,
    reorthonormalise,
    sns,
    svd_solve,
)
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

_numba_cache.drop_stale(__file__, _kernels, _so3, _linalg)


class StepParams(NamedTuple):
    """Everything the compiled step reads, typed (shapes for n joints).

    Attributes:
        dh, tool: the chain's kernel table ((n, 5) DH or (n, 12) placements) and T_flange_tool (4, 4).
        m: task dimension (6: pose, 3: position). kp, ko: H1 of (4.3) (1/s).
        k1: null-space gain (3.3). k3, qdot_h: the bound (3.4) (qdot_h <= 0: off).
        dls: damped least squares (else the exact J+ with the SVD fallback).
        lam_max, eps, rcond: damping and rank parameters.
        c_manip, c_posture, c_limits, c_extra: weights of manipulability (3.5), posture (4.1),
            joint-limit distance and of the Python objectives' gradient ``xi_extra``.
        theta_r, h2: the taught posture and diag(H2) (n,). obj_lower, obj_upper: the joint range
            of the joint-limit objective (n,).
        dt: control period (s). vmax: speed caps (n,) (inf: none). amax: acceleration bound (n,)
            (inf: none). lower, upper, margin, brake: the joint-position limit (+-inf: none) and its
            braking deceleration (n,).
        sns_always: run the saturation in the null space even when the command fits (tests).
        prev: the previous command (n,), updated by the step. xi_extra: (n + 1,) the Python
            objectives' gradient and value. box_lo, box_hi: the Python limits' box (n,).
    """

    dh: np.ndarray
    tool: np.ndarray
    m: int
    kp: float
    ko: float
    k1: float
    k3: float
    qdot_h: float
    dls: bool
    lam_max: float
    eps: float
    rcond: float
    c_manip: float
    c_posture: float
    c_limits: float
    c_extra: float
    theta_r: np.ndarray
    h2: np.ndarray
    obj_lower: np.ndarray
    obj_upper: np.ndarray
    dt: float
    vmax: np.ndarray
    amax: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    margin: float
    brake: np.ndarray
    sns_always: bool
    prev: np.ndarray
    xi_extra: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray


_2D = ("dh", "tool")  # the chain and tool tables; every other array field is a vector (n,) or (n + 1,)
_NUMBA_TYPE = {int: types.int64, float: types.float64, bool: types.boolean}
# The chain's tables are read-only arrays (the arm's): typed so here too, the step's calls of the
# kinematics kernels share the specialisations the rest of the package compiles (one compilation less).
_READONLY_2D = types.Array(types.float64, 2, "C", readonly=True)


@structref.register
class StepDataType(StructRefOf):
    """The numba type of :class:`StepData`: the fields of :class:`StepParams`, typed."""


class StepData(structref.StructRefProxy):
    """The compiled step's parameters: a structref built by :func:`pack` (opaque from Python)."""


def _field_type(name: str, ann: Any) -> Any:
    """The numba type of field ``name`` (annotated ``ann``) of :class:`StepParams`."""
    if ann is np.ndarray:
        return _READONLY_2D if name in _2D else types.float64[::1]
    return _NUMBA_TYPE[ann]


STEP_DATA = define(StepParams, StepDataType, StepData, _field_type)


@njit(cache=True)
def pack(P):  # pragma: no cover - compiled
    """The :class:`StepData` of a :class:`StepParams` (its arrays shared: writes to ``P.prev`` are seen)."""
    d = structref.new(STEP_DATA)
    d.dh = P.dh
    d.tool = P.tool
    d.m = P.m
    d.kp = P.kp
    d.ko = P.ko
    d.k1 = P.k1
    d.k3 = P.k3
    d.qdot_h = P.qdot_h
    d.dls = P.dls
    d.lam_max = P.lam_max
    d.eps = P.eps
    d.rcond = P.rcond
    d.c_manip = P.c_manip
    d.c_posture = P.c_posture
    d.c_limits = P.c_limits
    d.c_extra = P.c_extra
    d.theta_r = P.theta_r
    d.h2 = P.h2
    d.obj_lower = P.obj_lower
    d.obj_upper = P.obj_upper
    d.dt = P.dt
    d.vmax = P.vmax
    d.amax = P.amax
    d.lower = P.lower
    d.upper = P.upper
    d.margin = P.margin
    d.brake = P.brake
    d.sns_always = P.sns_always
    d.prev = P.prev
    d.xi_extra = P.xi_extra
    d.box_lo = P.box_lo
    d.box_hi = P.box_hi
    return d


@njit(cache=True, inline="always")
def objective_gradient(P, q, F, J, L, Qr, X, g, xi):  # pragma: no cover - compiled
    """xi = dp/dq (n,) of the weighted objectives; factors J = L Qr. Returns (w, p)."""
    P_theta_r = P.theta_r
    P_h2 = P.h2
    P_obj_lower = P.obj_lower
    P_obj_upper = P.obj_upper
    P_xi_extra = P.xi_extra
    P_c_manip = P.c_manip
    P_c_posture = P.c_posture
    P_c_limits = P.c_limits
    P_c_extra = P.c_extra
    n = q.shape[0]
    for c in range(n):
        xi[c] = 0.0
    pval = 0.0
    if P_c_manip != 0.0:
        H = np.empty((n, 6, n))
        hessian_one(F, J, H)
        w = manipulability_gradient_one(J, H, L, Qr, X, g)
        for c in range(n):
            xi[c] += P_c_manip * g[c]
        pval += P_c_manip * w
    else:
        w = gram_lower(J, L, Qr)
    c_post = P_c_posture
    if c_post != 0.0:  # p = -1/2 (q - q_r)^T H2 (q - q_r), xi = -H2 (q - q_r)   (4.1)-(4.2)
        for c in range(n):
            e = q[c] - P_theta_r[c]
            xi[c] -= c_post * P_h2[c] * e
            pval -= 0.5 * c_post * P_h2[c] * e * e
    c_lim = P_c_limits
    if c_lim != 0.0:  # p = -1/(2n) sum ((q - mid) / range)^2
        for c in range(n):
            mid = 0.5 * (P_obj_lower[c] + P_obj_upper[c])
            rng = P_obj_upper[c] - P_obj_lower[c]
            e = (q[c] - mid) / rng
            xi[c] -= c_lim * e / (n * rng)
            pval -= 0.5 * c_lim * e * e / n
    c_x = P_c_extra
    if c_x != 0.0:
        for c in range(n):
            xi[c] += c_x * P_xi_extra[c]
        pval += c_x * P_xi_extra[n]
    return w, pval


@njit(cache=True, inline="always")
def task_velocity(P, ref, T, p, phi, rdot):  # pragma: no cover - compiled
    """rdot_M = rdot* + H1 (r* - r) (m,), (4.3). Returns (|e_p|^2, |e_o|^2)."""
    P_kp = P.kp
    P_ko = P.ko
    P_m = P.m
    ep2 = 0.0
    for r in range(3):
        e = ref[r] - p[r]
        ep2 += e * e
        rdot[r] = ref[12 + r] + P_kp * e
    eo = 0.0
    if P_m == 6:
        Re = np.empty((3, 3))  # orientation error: log(R* R^T) in {0}
        for r in range(3):
            for c in range(3):
                s = 0.0
                for k in range(3):
                    s += ref[3 + 3 * r + k] * T[c, k]
                Re[r, c] = s
        so3_log(Re, phi)
        for r in range(3):
            rdot[3 + r] = ref[15 + r] + P_ko * phi[r]
            eo += phi[r] * phi[r]
    return ep2, eo


@njit(cache=True, inline="always")
def prologue(q, ref, P, F, T, J, L, Qr, X, g, xi, p, phi, rdot):  # pragma: no cover - compiled
    """What every step evaluates first at q (n,) for the reference ref (18,): the chain's frames
    F (n + 1, 4, 4), the tool pose T (4, 4) and its position p (3,), the Jacobian J (6, n) at p,
    the objectives' gradient xi (n,) (:func:`objective_gradient`, which factors J = L Qr and uses g
    and X as work arrays) and rdot_M (m,) with the orientation error phi (3,) (:func:`task_velocity`).

    Returns (w, the objectives' value p, |e_p|^2, |e_o|^2).
    """
    n = q.shape[0]
    frames_one(q, P.dh, F)
    tool_pose(F[n], P.tool, T)
    for r in range(3):
        p[r] = T[r, 3]
    jacobian_one(F, p, J)
    w, pval = objective_gradient(P, q, F, J, L, Qr, X, g, xi)
    ep2, eo = task_velocity(P, ref, T, p, phi, rdot)
    return w, pval, ep2, eo


@njit(cache=True, inline="always")
def task_factors(P, J, L, Qr):  # pragma: no cover - compiled
    """The task rows of J and their factors ``Jm = Lm Qm``: J, L, Qr for a pose task (m = 6), else
    the position rows (3, n) factored anew. Returns (Jm, Lm, Qm)."""
    if P.m == 6:
        return J, L, Qr
    n = J.shape[1]
    Jm = np.ascontiguousarray(J[:3, :])
    Lm = np.empty((3, 3))
    Qm = np.empty((3, n))
    gram_lower(Jm, Lm, Qm)
    return Jm, Lm, Qm


@njit(cache=True, inline="always")
def task_solve(P, Jm, Lm, Qm, rdot, y6, qdot):  # pragma: no cover - compiled
    """qdot = J+ rdot (n,): Qr^T L^-1 rdot while s_min >= eps, else the SVD. Returns (lam, svd_ran)."""
    P_eps = P.eps
    P_lam_max = P.lam_max
    P_rcond = P.rcond
    m, n = Jm.shape
    fast = not P.dls
    Linv = np.zeros((m, m))
    if fast:
        # Linv = L^-1 (lower triangular); 1 / ||L^-1||_F <= s_min(J) <= sqrt(m) / ||L^-1||_F
        fro = lower_inverse(Lm, Linv)
        fast = np.isfinite(fro) and fro * P_eps * P_eps <= 1.0
    if fast:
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
        return 0.0, 0.0
    lam, _ = svd_solve(Jm, rdot, P_lam_max, P_eps, P_rcond, qdot)
    return lam, 1.0


@njit(cache=True, inline="always")
def null_motion(P, Qm, Lm, xi, nul):  # pragma: no cover - compiled
    """nul = k1 (I - J+ J) xi (n,) with k1 capped by (3.4) and by the speed caps. Returns k1."""
    P_vmax = P.vmax
    P_rcond = P.rcond
    P_k1 = P.k1
    P_k3 = P.k3
    P_qdot_h = P.qdot_h
    n = xi.shape[0]
    reorthonormalise(Qm, Lm, P_rcond)
    project_null(Qm, xi, nul)
    k1 = P_k1
    if P_qdot_h > 0.0:
        s = 0.0
        for c in range(n):
            s += xi[c] * nul[c]  # xi^T N xi
        if s > 0.0:
            kb = P_k3 * P_qdot_h / np.sqrt(s)
            if kb < k1:
                k1 = kb
    for c in range(n):  # realisable: the null-space motion alone within every joint's speed cap
        a = abs(nul[c]) * k1
        if a > P_vmax[c]:
            k1 = P_vmax[c] / abs(nul[c])
    for c in range(n):
        nul[c] *= k1
    return k1


@njit(cache=True, inline="always")
def braking_speed(room, dt, a):  # pragma: no cover - compiled
    """The largest v >= 0 with ``v dt + v^2 / (2 a) <= room`` (stable form; a = inf: room / dt)."""
    if not room > 0.0:
        return 0.0
    if room == np.inf:
        return np.inf
    return 2.0 * room / (dt + np.sqrt(dt * dt + 2.0 * room / a))


@njit(cache=True, inline="always")
def joint_box(P, q, lo, hi):  # pragma: no cover - compiled
    """The intersection [lo, hi] (n,) of the limits' boxes; where the acceleration bound and the
    others cannot both hold, the speed and joint limits win. Returns the number of such conflicts.
    """
    P_vmax = P.vmax
    P_amax = P.amax
    P_lower = P.lower
    P_upper = P.upper
    P_brake = P.brake
    P_prev = P.prev
    P_box_lo = P.box_lo
    P_box_hi = P.box_hi
    P_dt = P.dt
    P_margin = P.margin
    n = q.shape[0]
    dt = P_dt
    margin = P_margin
    conflicts = 0
    for c in range(n):
        vm = P_vmax[c]
        vu = braking_speed(P_upper[c] - margin - q[c], dt, P_brake[c])
        vl = braking_speed(q[c] - (P_lower[c] + margin), dt, P_brake[c])
        hp = min(min(vm, vu), P_box_hi[c])
        lp = max(-min(vm, vl), P_box_lo[c])
        da = P_amax[c] * dt
        ha = P_prev[c] + da
        la = P_prev[c] - da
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


@njit(cache=True, inline="always")
def task_first_scale(qdot, nul, lo, hi, pullback):  # pragma: no cover - compiled
    """The largest beta in [0, 1] that keeps every joint whose task part ``qdot`` is inside its box
    [lo, hi] inside it with the null motion ``beta nul``; with ``pullback`` also a joint whose task
    part lies outside its box while ``nul`` pulls it back (it may not run past the box's other side)."""
    n = qdot.shape[0]
    beta = 1.0
    for c in range(n):
        tc = qdot[c]
        if lo[c] <= tc <= hi[c]:
            if nul[c] > 0.0 and tc + nul[c] * beta > hi[c]:
                beta = (hi[c] - tc) / nul[c]
            elif nul[c] < 0.0 and tc + nul[c] * beta < lo[c]:
                beta = (lo[c] - tc) / nul[c]
        elif pullback:  # the task part outside its box (a few 1e-8 beyond a bound at 0, say)
            if tc < lo[c] and nul[c] > 0.0 and tc + nul[c] * beta > hi[c]:
                beta = (hi[c] - tc) / nul[c]
            elif tc > hi[c] and nul[c] < 0.0 and tc + nul[c] * beta < lo[c]:
                beta = (lo[c] - tc) / nul[c]
    return beta


@njit(cache=True, inline="always")
def saturate(P, Jm, rdot, qdot, nul, lo, hi, lam, cmd, pullback=False, exact_first=False):  # pragma: no cover
    """cmd within [lo, hi]: the null motion scaled into the room the task leaves, then SNS.

    With ``pullback``, a joint whose task part lies outside its box while the null motion pulls it
    back bounds the null motion's scale too (without it, the null motion can run past the box's
    other side and SNS then drops it altogether: the "SNS rounding flaw", left in the closed form
    because mending it there changes the thesis figures; the Maciejewski-Klein step, whose large
    avoidance motion meets it often, asks for it). ``exact_first``: as :func:`._linalg.sns` (the
    Maciejewski-Klein step too).

    Without ``pullback``, where SNS finds no command with the null motion (the flaw's case: it would
    be dropped altogether), the null motion scaled with the pullback is tried before it is dropped.
    Where the flaw bit, the command otherwise alternated from step to step between the task alone
    and the task with the null motion, the acceleration bound's width apart (a 2-cycle with SNS on
    every other step: Sawyer held at its default start, 5.7x Baxter's step time); the steps that
    reach a command without dropping the null motion are unchanged, bit for bit.

    Returns (scale, clamped, lam, svd_ran, fallback, k1 factor).
    """
    P_eps = P.eps
    P_lam_max = P.lam_max
    P_rcond = P.rcond
    n = qdot.shape[0]
    beta = task_first_scale(qdot, nul, lo, hi, pullback)
    for c in range(n):
        cmd[c] = nul[c] * beta
    if not P.sns_always and fits_unscaled(qdot, cmd, lo, hi):  # common case: nothing clamped
        for c in range(n):
            nul[c] = cmd[c]
            cmd[c] = cmd[c] + qdot[c]
        return 1.0, 0, lam, 0.0, 0.0, beta
    nul0 = nul.copy()  # the unscaled null motion (SNS modifies nul), for the pulled-back retry
    for c in range(n):
        nul[c] = cmd[c]
    best_s, nclamp, lam1, sing1, partial = sns(
        Jm, rdot, qdot, nul, lo, hi, lam, P_lam_max, P_eps, P_rcond, cmd, exact_first
    )
    if best_s < 0.0 and not pullback:  # before dropping the null motion: scaled with the pullback
        beta2 = task_first_scale(qdot, nul0, lo, hi, True)
        if beta2 < beta:
            beta = beta2
            for c in range(n):
                nul[c] = nul0[c] * beta
            if not P.sns_always and fits_unscaled(qdot, nul, lo, hi):
                for c in range(n):
                    cmd[c] = nul[c] + qdot[c]
                return 1.0, 0, lam, sing1, 0.0, beta
            best_s, nclamp, lam1, sing2, partial = sns(  # False spelt out: the first call's specialisation
                Jm, rdot, qdot, nul, lo, hi, lam, P_lam_max, P_eps, P_rcond, cmd, False
            )
            sing1 = max(sing1, sing2)
    if best_s < 0.0:  # no room for the null motion: the task alone
        beta = 0.0
        for c in range(n):
            nul[c] = 0.0
        best_s, nclamp, lam1, sing1, partial = sns(  # False spelt out: the first call's specialisation
            Jm, rdot, qdot, nul, lo, hi, lam, P_lam_max, P_eps, P_rcond, cmd, False
        )
    if best_s >= 0.0:
        return best_s, nclamp, lam1, sing1, partial, beta
    return 0.0, 0, lam1, sing1, 1.0, beta  # no scaled solution fits: clamped joint by joint


@njit(cache=True, inline="always")
def finish(P, cmd, lo, hi, out, w, pval, k1, scale, ep2, eo, lam, sing, nclamp, fallback):  # pragma: no cover
    """The end of a closed-form step: ``cmd`` clipped into its box [lo, hi] (rounding), flagged where
    it moves at the acceleration bound, written to ``out[:n]`` and kept as the previous command;
    then the diagnostics (``ep2``, ``eo``: the squared position and orientation errors)."""
    n = cmd.shape[0]
    accel = 0.0
    prev = P.prev
    for c in range(n):
        x = min(max(cmd[c], lo[c]), hi[c])
        if abs(x - prev[c]) >= P.amax[c] * P.dt * (1.0 - 1e-9):
            accel = 1.0
        out[c] = x
        prev[c] = x
    out[n + B.W] = w
    out[n + B.P] = pval
    out[n + B.K1] = k1
    out[n + B.SCALE] = scale
    out[n + B.EP] = np.sqrt(ep2)
    out[n + B.EO] = np.sqrt(eo)
    out[n + B.LAM] = lam
    out[n + B.SING] = sing
    out[n + B.CLAMPED] = nclamp
    out[n + B.FALLBACK] = fallback
    out[n + B.ACCEL] = accel
    out[n + B.SOLVER] = 0.0
    out[n + B.CLEARANCE] = np.inf


@njit(cache=True)
def closed_form_step(q, ref, P, out):  # pragma: no cover - compiled
    """One step of (3.3) with (4.3); writes ``out`` (n + N_DIAG,): qdot then the diagnostics.

    Args:
        q: joint angles (n,) (rad). ref: the packed reference (18,).
        P: the :class:`StepData` of a :class:`StepParams` (``P.prev`` becomes this step's command).
        out: the command buffer, slots in :mod:`~baxter_redundancy.control.resolvers.buffer`.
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
    rdot = rdot6[: P.m]
    w, pval, ep2, eo = prologue(q, ref, P, F, T, J, L, Qr, X, g, xi, p, phi, rdot)
    Jm, Lm, Qm = task_factors(P, J, L, Qr)
    lam, sing = task_solve(P, Jm, Lm, Qm, rdot, y6, qdot)
    k1 = null_motion(P, Qm, Lm, xi, nul)
    finite = True
    for c in range(n):
        if not (np.isfinite(nul[c]) and np.isfinite(qdot[c])):
            finite = False
    joint_box(P, q, lo, hi)
    scale = 0.0
    nclamp = 0
    if finite:
        scale, nclamp, lam1, sing1, fallback, beta = saturate(P, Jm, rdot, qdot, nul, lo, hi, lam, cmd)
        k1 *= beta
        if sing1 > 0.0:
            sing = 1.0
            lam = lam1
    else:
        fallback = 1.0
        for c in range(n):
            cmd[c] = 0.0  # brake as hard as allowed
    finish(P, cmd, lo, hi, out, w, pval, k1, scale, ep2, eo, lam, sing, nclamp, fallback)
