"""A numpy reference of the whole closed-form control step (tests only, not shipped).

Plain numpy, one statement per rule, written from the thesis and the documented rules rather
than from the compiled code's arithmetic:

* the task velocity with error feedback (4.3): ``rdot = rdot* + H1 (r* - r)``, the orientation
  error ``log(R* R^T)`` in {0};
* the objective gradient xi: manipulability (3.5), taught posture (4.1)-(4.2), joint-limit
  distance, weighted;
* ``J+ rdot`` (1.36): the exact pseudo-inverse while ``s_min >= eps`` (the step's test is the
  bound ``1 / ||J+||_F >= eps``), else the SVD with the adaptive damping
  ``lambda^2 = (1 - (s_min / eps)^2) lambda_max^2`` for ``s_min < eps`` (truncated Moore-Penrose
  where ``lambda = 0``);
* the null-space term ``(I - J+ J) k1 xi`` (3.3) with ``k1`` capped by the bound (3.4)
  ``k1 <= k3 qdot_H / sqrt(xi^T N xi)`` and by the speed caps (the null motion alone within them);
* the per-joint boxes: speed cap, acceleration bound ``|v - v_prev| <= a dt`` and the joint limit
  with braking ``v dt + v^2 / (2 a) <= room`` (where the acceleration bound conflicts with the
  others, the others win);
* task first: the null motion is scaled by the largest ``beta`` in [0, 1] that keeps every joint
  whose task part is inside its box inside it;
* where saturation (below) finds no command with that null motion, it is tried once more scaled
  by the largest ``beta`` that also keeps every joint whose task part is outside its box, the null
  motion pulling it back, from running past the box's other side; then it is dropped;
* saturation in the null space (Flacco, Khatib, De Luca 2012): the largest task scale s in [0, 1]
  that fits; if s < 1 the most critical joint is clamped at its bound and the task resolved again
  with the others, the best scaled solution kept; without any, the null motion is dropped and
  the task alone saturated; without any still, the command is clamped joint by joint;
* the diagnostics of :mod:`baxter_redundancy.control.resolvers.buffer`.

:func:`reference_step` also reports ``ties``: the decisions taken within a relative 1e-9 of their
threshold, where the compiled step may take the other, equally valid branch (rounding decides).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._step import StepParams
from baxter_redundancy.robots.arm import Arm

TIE = 1e-9  # a decision this close (relative) to its threshold is a tie


class Reference(NamedTuple):
    """What :func:`reference_step` returns (see there)."""

    out: np.ndarray
    ties: list[str]
    size: float
    cond: float
    k1_capped: float
    k1_xi: float
    a_crit: float
    nul_crit: float


def _near(x: float, y: float) -> bool:
    """x and y finite and within TIE (relative) of each other: rounding may order them either way."""
    return bool(np.isfinite(x) and np.isfinite(y) and abs(x - y) <= TIE * max(1.0, abs(x), abs(y)))


def so3_log(R: np.ndarray) -> np.ndarray:
    """The rotation vector phi (3,) of R (rotations by less than pi)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(c)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-8:
        return vee / 2.0
    return theta / (2.0 * np.sin(theta)) * vee


def damped_solve(J: np.ndarray, r: np.ndarray, lam_max: float, eps: float, rcond: float):
    """J+_lambda r from the SVD with the adaptive damping.

    Returns (x, lambda, s_min, s_max, cond) with cond = ||J|| ||J+_lambda|| (2-norms).
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = (1.0 - (s[-1] / eps) ** 2) * lam_max**2 if lam_max > 0.0 and s[-1] < eps else 0.0
    if lam2 > 0.0:
        g = s / (s**2 + lam2)
    else:
        g = np.where((s > rcond * s[0]) & (s > 0.0), 1.0 / np.where(s > 0.0, s, 1.0), 0.0)
    return Vt.T @ (g * (U.T @ r)), np.sqrt(lam2), s[-1], s[0], s[0] * g.max()


def objective(P: StepParams, arm: Arm, q: np.ndarray, J6: np.ndarray):
    """(xi (n,), w, p): the weighted objectives' gradient and value, and w at q."""
    n = q.size
    w = float(np.prod(np.linalg.svd(J6, compute_uv=False)))  # sqrt(det(J J^T)) (3.5)
    xi, p = np.zeros(n), 0.0
    if P.c_manip:
        xi += P.c_manip * arm.manipulability_gradient(q, check_limits=False)
        p += P.c_manip * w
    if P.c_posture:
        e = q - P.theta_r
        xi -= P.c_posture * P.h2 * e
        p -= 0.5 * P.c_posture * float(e @ (P.h2 * e))
    if P.c_limits:
        rng = P.obj_upper - P.obj_lower
        e = (q - 0.5 * (P.obj_lower + P.obj_upper)) / rng
        xi -= P.c_limits * e / (n * rng)
        p -= 0.5 * P.c_limits * float(e @ e) / n
    if P.c_extra:
        xi += P.c_extra * P.xi_extra[:n]
        p += P.c_extra * P.xi_extra[n]
    return xi, w, p


def braking_speed(room: np.ndarray, dt: float, a: np.ndarray) -> np.ndarray:
    """The largest v >= 0 with v dt + v^2 / (2 a) <= room (0 where room <= 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        v = -a * dt + np.sqrt((a * dt) ** 2 + 2.0 * a * room)  # the root of v^2 / (2a) + v dt - room
        v = np.where(np.isinf(a), room / dt, v)
    return np.where(room > 0.0, v, 0.0)


def boxes(P: StepParams, q: np.ndarray, prev: np.ndarray):
    """The joint boxes (lo, hi) (n,) for the next dt."""
    v_up = braking_speed(P.upper - P.margin - q, P.dt, P.brake)
    v_down = braking_speed(q - P.lower - P.margin, P.dt, P.brake)
    hp = np.minimum(np.minimum(P.vmax, v_up), P.box_hi)  # speed cap and joint limit
    lp = np.maximum(-np.minimum(P.vmax, v_down), P.box_lo)
    ha, la = prev + P.amax * P.dt, prev - P.amax * P.dt  # acceleration bound
    lo, hi = np.maximum(lp, la), np.minimum(hp, ha)
    lo, hi = np.where(la > hp, hp, lo), np.where(la > hp, hp, hi)  # conflict: the others win
    lo, hi = np.where(ha < lp, lp, lo), np.where(ha < lp, lp, hi)
    return lo, hi


def sns(
    J, rdot, a0, qN, lo, hi, lam0, P: StepParams, ties: list[str], acc: dict[str, list[float]], slack: float
):
    """Saturation in the null space. Returns (s, clamped, lam, svd_ran, partial, cmd, |a| of the joint
    that set s); s < 0: none."""
    m, n = J.shape
    a, b = a0.copy(), qN.copy()
    qN = qN.copy()
    free = np.ones(n, dtype=bool)
    best_s, best_clamp, cmd, a_crit = -1.0, 0, None, np.inf
    lam, svd_ran, partial, nclamp = lam0, 0.0, 0.0, 0
    for it in range(n + 1):
        if it > 0:  # resolve with the clamped joints' columns removed
            Jw = np.where(free, J, 0.0)
            lam_it = P.lam_max if lam0 > 0.0 else 0.0
            a, lam_k, smin, smax, cond = damped_solve(Jw, rdot, lam_it, P.eps, P.rcond)
            c = damped_solve(Jw, J @ qN, lam_it, P.eps, P.rcond)[0]
            if lam0 == 0.0:
                if _near(smin, 1e-8 * smax):
                    ties.append("rank of the reduced task")
                if not smin > 1e-8 * smax:  # the clamps cost the task rank
                    if P.lam_max <= 0.0 or best_s > 0.0:
                        break
                    a, lam_k, _, _, cond = damped_solve(Jw, rdot, P.lam_max, P.eps, P.rcond)
                    c = damped_solve(Jw, J @ qN, P.lam_max, P.eps, P.rcond)[0]
                    partial = 1.0
            lam, svd_ran = lam_k, 1.0
            acc["cond"].append(cond)
            b = np.where(free, qN - c, qN)
            a = np.where(free, a, 0.0)
            acc["size"].append(max(np.abs(a).max(), np.abs(b).max()))
        # the range of s with lo <= b + s a <= hi for every free joint
        ups, lows = [], [(0.0, -1)]
        for j in np.flatnonzero(free):
            if a[j] > 0.0:
                ups.append(((hi[j] - b[j]) / a[j], j, True))
                lows.append(((lo[j] - b[j]) / a[j], j))
            elif a[j] < 0.0:
                ups.append(((lo[j] - b[j]) / a[j], j, False))
                lows.append(((hi[j] - b[j]) / a[j], j))
            elif not lo[j] - slack * max(1.0, abs(b[j])) <= b[j] <= hi[j] + slack * max(1.0, abs(b[j])):
                ups.append((-np.inf, j, b[j] > hi[j]))
        ups.sort(key=lambda t: t[0])
        crit = ups[0] if ups and ups[0][0] < 1.0 - slack else None  # (slack: a scale within it of 1 is 1)
        s_up = 1.0 if crit is None else min(ups[0][0], np.nextafter(1.0, 0.0))
        s_lo, j_lo = max(lows)
        s_lo -= slack  # (slack: a lower bound within it of a scale is not above it)
        if crit is not None and j_lo != crit[1] and _near(s_up, s_lo):
            ties.append("task scale at its lower bound")
        if len(ups) > 1 and crit is not None and _near(ups[0][0], ups[1][0]):
            ties.append("two critical joints")
        if s_up >= 1.0 and s_lo <= 1.0:
            return 1.0, nclamp, lam, svd_ran, partial, b + a, np.inf
        if s_up >= s_lo and _near(s_up, best_s):
            ties.append("equal scales")  # e.g. the clamped joint did not move the task
        if s_up >= s_lo and s_up > best_s:
            best_s, best_clamp, cmd = s_up, nclamp, b + s_up * a
            a_crit = abs(a[crit[1]])
        if crit is None or n - nclamp - 1 < m:
            break
        _, j, at_hi = crit
        free[j] = False  # clamp the most critical joint at the bound it reaches
        qN[j] = hi[j] if at_hi else lo[j]
        nclamp += 1
    if best_s < 0.0:
        cmd = b + a
    return best_s, best_clamp, lam, svd_ran, partial, cmd, a_crit


def reference_step(
    P: StepParams, arm: Arm, q: np.ndarray, ref: np.ndarray, prev: np.ndarray, slack: float = 0.0
):
    """One closed-form step in numpy.

    Returns:
        out (n + N_DIAG,): the command then the diagnostics, slots of ``buffer``.
        ties: the decisions taken within TIE of their threshold (another branch equally valid).
        size: the largest entry of J+ rdot, of the null motion, of the command and of the
            saturation's a and b.
        k1_xi: the largest entry of k1 xi: the null motion is k1 xi less its row-space part, its
            rounding is that of k1 xi.
        cond: the largest ``||J|| ||J+||`` of the task matrices solved (J, and the reduced ones
            of the saturation; J+ the inverse applied: exact, truncated or damped). The command's rounding error is about ``eps * cond * size``.
        k1_capped: k1 after (3.4) and the speed caps, before the task-first factor beta (which
            loses digits where a joint's task part is close to its bound: ``(hi - t) / nul``).
        a_crit, nul_crit: |a| of the joint that set the task scale ``(hi - b) / a`` and |nul| of the
            one that set beta (inf: none): a command error d moves them by d / a_crit, d / nul_crit.

    ``slack`` > 0: a command within ``slack`` (relative) of its box counts as inside it and a task
    scale within ``slack`` of 1 as 1; ``slack`` < 0: the other way. Those decisions are ties where
    the null motion, scaled into the room the task leaves, puts a joint's command on its bound up
    to rounding; ``slack = +-1e-9`` give the two branches.
    """
    n, m = q.size, P.m
    ties: list[str] = []
    T = arm.fk(q, check_limits=False)
    J6 = arm.jacobian(q, check_limits=False)  # (6, n), rows [v; omega]
    xi, w, pval = objective(P, arm, q, J6)
    # task velocity with error feedback (4.3)
    e_p = ref[:3] - T[:3, 3]
    phi = so3_log(ref[3:12].reshape(3, 3) @ T[:3, :3].T) if m == 6 else np.zeros(3)
    rdot = np.concatenate([ref[12:15] + P.kp * e_p, ref[15:18] + P.ko * phi])[:m]
    J = J6[:m]
    # J+ rdot: exact while 1 / ||J+||_F >= eps, else the adaptive damping
    s = np.linalg.svd(J, compute_uv=False)
    fro2 = float(np.sum(1.0 / s**2)) if s[-1] > 0.0 else np.inf
    if not P.dls and _near(fro2 * P.eps**2, 1.0):
        ties.append("exact / damped branch")
    if not P.dls and fro2 * P.eps**2 <= 1.0:
        qdot, lam, svd_ran = np.linalg.pinv(J) @ rdot, 0.0, 0.0
        cond = s[0] / s[-1]
    else:
        qdot, lam, _, _, cond = damped_solve(J, rdot, P.lam_max, P.eps, P.rcond)
        svd_ran = 1.0
    acc = {"cond": [cond], "size": [1e-300]}  # of every task matrix solved, of every a and b
    # null-space term (3.3) with the bound (3.4) and the speed caps
    _, sv, Vt = np.linalg.svd(J)
    V_row = Vt[:m][sv > P.rcond * sv[0]]
    nul = xi - V_row.T @ (V_row @ xi)  # (I - J+ J) xi
    k1 = P.k1
    xNx = float(xi @ nul)
    if P.qdot_h > 0.0 and xNx > 0.0:
        k1 = min(k1, P.k3 * P.qdot_h / np.sqrt(xNx))
    with np.errstate(divide="ignore"):
        k1 = min(k1, float(np.min(np.where(np.abs(nul) * k1 > P.vmax, P.vmax / np.abs(nul), np.inf))))
    nul = k1 * nul
    k1_capped = k1
    lo, hi = boxes(P, q, prev)
    scale, nclamp, fallback, a_crit, nul_crit = 0.0, 0, 0.0, np.inf, np.inf
    if np.all(np.isfinite(nul)) and np.all(np.isfinite(qdot)):
        # task first: the null motion within the room the task part leaves in its boxes
        inside = (lo <= qdot) & (qdot <= hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(nul > 0.0, (hi - qdot) / nul, np.where(nul < 0.0, (lo - qdot) / nul, np.inf))
        # pulled back: a joint whose task part is outside its box, the null motion pulling it back,
        # may not run past the box's other side either
        back = ((qdot < lo) & (nul > 0.0)) | ((qdot > hi) & (nul < 0.0))
        room_back = np.where(inside | back, room, np.inf)
        room = np.where(inside, room, np.inf)
        beta = min(1.0, float(np.min(room)))
        nul_crit = abs(nul[np.argmin(room)]) if beta < 1.0 else np.inf
        nul_full = nul
        nul = beta * nul
        cmd = qdot + nul
        acc["size"].append(max(np.abs(qdot).max(), np.abs(nul).max(), np.abs(cmd).max()))
        tol = slack * np.maximum(1.0, np.abs(cmd))
        if P.sns_always or not np.all((lo - tol <= cmd) & (cmd <= hi + tol)):
            best, nclamp, lam1, svd1, partial, cmd, a_crit = sns(
                J, rdot, qdot, nul, lo, hi, lam, P, ties, acc, slack
            )
            beta_back = min(1.0, float(np.min(room_back)))
            if best < 0.0 and beta_back < beta:  # before dropping the null motion: pulled back
                beta = beta_back
                nul = beta * nul_full
                cmd = qdot + nul
                tol = slack * np.maximum(1.0, np.abs(cmd))
                if not P.sns_always and np.all((lo - tol <= cmd) & (cmd <= hi + tol)):
                    best, nclamp, partial, a_crit, lam1 = 1.0, 0, 0.0, np.inf, lam
                else:
                    best, nclamp, lam1, svd2, partial, cmd, a_crit = sns(
                        J, rdot, qdot, nul, lo, hi, lam, P, ties, acc, slack
                    )
                    svd1 = max(svd1, svd2)
            if best < 0.0:  # no room for the null motion: the task alone
                beta = 0.0
                best, nclamp, lam1, svd1, partial, cmd, a_crit = sns(
                    J, rdot, qdot, 0 * nul, lo, hi, lam, P, ties, acc, slack
                )
            if svd1:
                svd_ran, lam = 1.0, lam1
            if best >= 0.0:
                scale, fallback = best, partial
            else:
                scale, nclamp, fallback = 0.0, 0, 1.0
        else:
            scale = 1.0
        k1 *= beta
    else:
        cmd, fallback = np.zeros(n), 1.0  # brake as hard as allowed
    x = np.clip(cmd, lo, hi)
    moved, thr = np.abs(x - prev), P.amax * P.dt * (1.0 - 1e-9)
    if np.any(np.abs(moved - thr) <= 1e-12 * thr):  # the flag's threshold has a 1e-9 slack
        ties.append("acceleration flag")
    out = np.empty(n + B.N_DIAG)
    out[:n] = x
    out[n + B.W], out[n + B.P], out[n + B.K1], out[n + B.SCALE] = w, pval, k1, scale
    out[n + B.EP], out[n + B.EO] = np.linalg.norm(e_p), np.linalg.norm(phi)
    out[n + B.LAM], out[n + B.SING], out[n + B.CLAMPED] = lam, svd_ran, nclamp
    out[n + B.FALLBACK], out[n + B.ACCEL] = fallback, float(np.any(moved >= thr))
    out[n + B.SOLVER], out[n + B.CLEARANCE] = 0.0, np.inf
    return Reference(
        out,
        ties,
        max(acc["size"]),
        max(acc["cond"]),
        k1_capped,
        k1_capped * np.abs(xi).max(),
        a_crit,
        nul_crit,
    )
