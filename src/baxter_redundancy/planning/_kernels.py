"""Compiled pieces of the path planner (:mod:`.planner`): continuation of self-motion samples along a
path, and the clearance and manipulability of many postures, in parallel (numba threads).

They call the kinematics kernels (forward kinematics, Jacobian, Gram determinant), the IK corrector
(:func:`baxter_redundancy.kinematics._ik_kernels.newton_project`) and the proximity kernel of
``geometry`` (:func:`baxter_redundancy.geometry._distance_kernels.proximity`, on the packed model a
``ProximityModel`` exposes as ``compiled``): no second copy of the maths.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from baxter_redundancy import _numba_cache
from baxter_redundancy.geometry import _distance_kernels as _dk
from baxter_redundancy.kinematics import _ik_kernels as _ik
from baxter_redundancy.kinematics import _kernels as _kin

_numba_cache.drop_stale(__file__, _dk, _ik, _kin)


@njit(cache=True, parallel=True)
def continue_nodes(Ts, Q, dh, tool, lower, upper, tol, max_iter, valid):  # pragma: no cover - compiled
    """Carry M postures along K + 1 poses by minimum-norm re-projection, each seeded from its last.

    Args:
        Ts: the poses (K + 1, 4, 4) in {0}.
        Q: (K + 1, M, n); ``Q[0]`` holds the postures of pose 0 (on it); rows 1.. are written.
        dh, tool: the chain's kernel table and T_flange_tool. lower, upper: joint limits (n,).
        tol: the corrector's tolerance (m and rad). max_iter: its iterations per pose.
        valid: (K + 1, M) bool, written: the posture reaches the pose to ``tol`` within the limits
            (``valid[0]`` is set by the caller).
    """
    K1, M, n = Q.shape
    for j in prange(M):
        q = Q[0, j].copy()
        for k in range(1, K1):
            dp, th, _ = _ik.newton_project(Ts[k], q, dh, tool, lower, upper, tol, max_iter, False)
            ok = dp <= tol and th <= tol
            for i in range(n):
                if q[i] < lower[i] or q[i] > upper[i]:
                    ok = False
            Q[k, j] = q
            valid[k, j] = ok


@njit(cache=True, parallel=True)
def project_many(Ts, Q, dh, tool, lower, upper, tol, max_iter, ok):  # pragma: no cover - compiled
    """Re-project postures Q (N, n) (in place) onto poses Ts (N, 4, 4); ok (N,) as in continue_nodes."""
    N, n = Q.shape
    for k in prange(N):
        q = Q[k].copy()
        dp, th, _ = _ik.newton_project(Ts[k], q, dh, tool, lower, upper, tol, max_iter, False)
        good = dp <= tol and th <= tol
        for i in range(n):
            if q[i] < lower[i] or q[i] > upper[i]:
                good = False
        Q[k] = q
        ok[k] = good


@njit(cache=True, parallel=True)
def measures(
    Q, times, dh, tool, static, have_other, q_o, qd_o, influence, n_rows, chunk, d_out, w_out
):  # pragma: no cover - compiled
    """Smallest signed distance (m) and manipulability w of postures Q (N, n) at times (N,) (s).

    ``d_out[k]`` is the smallest d of the proximity model's pairs at (Q[k], times[k]) (``influence``
    when no pair is nearer); ``w_out[k]`` is Yoshikawa's w (2.4) of the 6D Jacobian. ``n_rows`` is
    the model's most pairs (its ``compiled`` rows' length); ``chunk`` postures per thread task.
    Postures that are not finite get d = -inf.
    """
    N, n = Q.shape
    n_chunks = (N + chunk - 1) // chunk
    for c in prange(n_chunks):
        out = np.empty((n_rows, _dk.NCOL + 3))
        F = np.empty((n + 1, 4, 4))
        T = np.empty((4, 4))
        J = np.empty((6, n))
        L = np.empty((6, 6))
        Qr = np.empty((6, n))
        for k in range(c * chunk, min(N, (c + 1) * chunk)):
            q = Q[k]
            m = _dk.proximity(q, static, times[k], have_other, q_o, qd_o, influence, out)
            if m < 0:
                d_out[k] = -np.inf
                w_out[k] = 0.0
                continue
            d = influence
            for r in range(m):
                if out[r, 0] < d:
                    d = out[r, 0]
            d_out[k] = d
            _kin.frames_one(q, dh, F)
            _kin.tool_pose(F[n], tool, T)
            _kin.jacobian_one(F, T[:3, 3], J)
            w_out[k] = _kin.gram_lower(J, L, Qr)


@njit(cache=True)
def approach_gain(
    Q, times, static, have_other, q_o, qd_o, influence, n_rows, d_s, dt
):  # pragma: no cover - compiled
    """The least damper gain xi (m/s) under which every pair of the proximity model keeps to the
    dampers' approach bound over consecutive postures Q (N, n) at times (N,) (s), steps of dt (s):
    the largest ``-(d_i - d_s) / dt * ln((d_1 - d_s) / (min(d_0, d_i) - d_s))`` over the pairs (the
    same kind, link and other shape at both instants) that come nearer within d_i = ``influence``;
    0 where none does, inf where one reaches d_s, -1 where the proximity kernel fails."""
    N = Q.shape[0]
    a = np.empty((n_rows, _dk.NCOL + 3))
    b = np.empty((n_rows, _dk.NCOL + 3))
    need = 0.0
    if N == 0:
        return need
    ma = _dk.proximity(Q[0], static, times[0], have_other, q_o, qd_o, influence, a)
    if ma < 0:
        return -1.0
    for k in range(1, N):
        mb = _dk.proximity(Q[k], static, times[k], have_other, q_o, qd_o, influence, b)
        if mb < 0:
            return -1.0
        ia = a.view(np.int64)
        ib = b.view(np.int64)
        for r in range(mb):
            d1 = b[r, 0]
            for j in range(ma):
                if (ib[r, _dk.NCOL] == ia[j, _dk.NCOL] and ib[r, _dk.NCOL + 1] == ia[j, _dk.NCOL + 1]
                        and ib[r, _dk.NCOL + 2] == ia[j, _dk.NCOL + 2]):  # fmt: skip
                    d0 = min(a[j, 0], influence)
                    if d1 < d0:
                        if not d1 > d_s:
                            return np.inf
                        g = -(influence - d_s) / dt * np.log((d1 - d_s) / (d0 - d_s))
                        if g > need:
                            need = g
                    break
        a, b = b, a
        ma = mb
    return need


@njit(cache=True)
def approach_score(D, a, i, b, j, damp):  # pragma: no cover - compiled
    """How far (in units of d_ref) the move from sample i at instant a to sample j at instant b brings
    the nearest shape closer than the QP's velocity dampers let a pair approach, ``d' >= -xi (d - d_s) /
    (d_i - d_s)`` within d_i: ``((D[b, j] - d_s) - (min(D[a, i], d_i) - d_s) * decay ** (b - a)) / d_ref``
    where that is negative, else +inf (within the bound, or ``D[b, j] >= d_i``).

    ``damp`` = (decay per instant = exp(-xi dt / (d_i - d_s)), d_s, d_i, d_ref); decay < 0: +inf.
    """
    if damp[0] < 0.0:
        return np.inf
    db = D[b, j]
    if db >= damp[2]:
        return np.inf
    da = min(D[a, i], damp[2])
    x = db - damp[1] - (da - damp[1]) * damp[0] ** (b - a)
    return np.inf if x >= 0.0 else x / damp[3]


@njit(cache=True)
def bottleneck_dp(
    Q, ok, score, bounds, span, step, closed, smooth, j0, back, D, damp
):  # pragma: no cover - compiled
    """Dynamic programming over M samples at the stride boundaries ``bounds`` (B,) of K + 1 instants.

    An edge from sample i at instant a = bounds[s] to sample j at b = bounds[s + 1] is allowed when
    every joint's change ``|Q[b, j] - Q[a, i]|`` is at most ``step * (b - a)`` (``step`` (n,): the
    joint's largest change per instant) and its change along the self-motion ``|Q[b, j] - Q[b, i]|``
    (beyond what staying at sample i would move it) at most ``step * span[s]`` (``span[s] <= b - a``:
    less near the start, where the self-motion leaves rest within the acceleration cap) and every sample from i to j (along the self-motion, the
    shorter way round on a closed curve) is ``ok`` at every instant a..b; its score is the smallest
    ``score`` over those samples and instants. The value of a sample is the best bottleneck (largest
    smallest edge score) of a sequence from sample j0 at instant 0; ties go to the largest sum of
    edge scores less ``smooth`` times the joint-space length of the moves. With ``damp[0] >= 0`` an
    edge's score is at most its :func:`approach_score` (negative where it approaches faster than the
    dampers allow), so a plan within the dampers' approach rate is preferred to any that is not.

    Args:
        Q: (K + 1, M, n) postures. ok: (K + 1, M) bool. score: (K + 1, M).
        bounds: (B,) int64 instants, 0 first and K last. span: (B - 1,) float. step: (n,). closed: the
            samples form a loop.
        smooth: tie-break weight (1/rad). j0: the start sample.
        back: (B - 1, M) int64, written: the offset o of the best edge into j (source j - o).
        D: (K + 1, M) clearances (m). damp: (4,) the approach bound (:func:`approach_score`).

    Returns:
        (value (M,), tie-break sum (M,), the first segment after which no sample is reachable, or -1).
    """
    M = Q.shape[1]
    n = Q.shape[2]
    V = np.full(M, -np.inf)
    S = np.zeros(M)
    if not ok[0, j0]:
        return V, S, 0
    V[j0] = np.inf
    seg_ok = np.empty(M, dtype=np.bool_)
    seg_sc = np.empty(M)
    V2 = np.empty(M)
    S2 = np.empty(M)
    half = M // 2 if closed else M - 1
    for s in range(bounds.shape[0] - 1):
        a = bounds[s]
        b = bounds[s + 1]
        for j in range(M):
            good = True
            sc = np.inf
            for k in range(a, b + 1):
                if not ok[k, j]:
                    good = False
                if score[k, j] < sc:
                    sc = score[k, j]
            seg_ok[j] = good
            seg_sc[j] = sc
        any_alive = False
        for j in range(M):
            bestV = -np.inf
            bestS = -np.inf
            besto = 0
            if seg_ok[j]:
                for sgn in (1, -1):
                    run = seg_sc[j]
                    for o in range(0 if sgn == 1 else 1, half + 1):
                        i = j - sgn * o
                        if closed:
                            i = i % M
                        elif i < 0 or i >= M:
                            break
                        if not seg_ok[i]:
                            break
                        if seg_sc[i] < run:
                            run = seg_sc[i]
                        if V[i] == -np.inf:
                            continue
                        fits = True
                        L2 = 0.0
                        for c in range(n):
                            dq = Q[b, j, c] - Q[a, i, c]
                            L2 += dq * dq
                            if (
                                abs(dq) > step[c] * (b - a)
                                or abs(Q[b, j, c] - Q[b, i, c]) > step[c] * span[s]
                            ):
                                fits = False
                                break
                        if not fits:
                            continue
                        ap = approach_score(D, a, i, b, j, damp)
                        er = run if run < ap else ap
                        cand = V[i] if V[i] < er else er
                        tie = S[i] + run - smooth * np.sqrt(L2)
                        if cand > bestV or (cand == bestV and tie > bestS):
                            bestV = cand
                            bestS = tie
                            besto = sgn * o
            V2[j] = bestV
            S2[j] = bestS if bestV > -np.inf else 0.0
            back[s, j] = besto
            if bestV > -np.inf:
                any_alive = True
        V[:] = V2
        S[:] = S2
        if not any_alive:
            return V, S, s
    return V, S, -1


@njit(cache=True)
def grow_once(Q, ok, a, b, span, step, closed, reach, out, pred):  # pragma: no cover - compiled
    """The samples at instant b reachable by one edge (as in :func:`bottleneck_dp`) from ``reach``
    (M,) bool at instant a: ``out`` (M,) bool, and ``pred`` (M,) int64 one source of each (-1: none)."""
    M = Q.shape[1]
    n = Q.shape[2]
    half = M // 2 if closed else M - 1
    seg_ok = np.empty(M, dtype=np.bool_)
    for j in range(M):
        good = True
        for k in range(a, b + 1):
            if not ok[k, j]:
                good = False
        seg_ok[j] = good
    for j in range(M):
        out[j] = False
        pred[j] = -1
        if not seg_ok[j]:
            continue
        for sgn in (1, -1):
            if out[j]:
                break
            for o in range(0 if sgn == 1 else 1, half + 1):
                i = j - sgn * o
                if closed:
                    i = i % M
                elif i < 0 or i >= M:
                    break
                if not seg_ok[i]:
                    break
                if not reach[i]:
                    continue
                fits = True
                for c in range(n):
                    if (
                        abs(Q[b, j, c] - Q[a, i, c]) > step[c] * (b - a)
                        or abs(Q[b, j, c] - Q[b, i, c]) > step[c] * span
                    ):
                        fits = False
                        break
                if fits:
                    out[j] = True
                    pred[j] = i
                    break


@njit(cache=True)
def flood(okk, closed, reach, out, pred):  # pragma: no cover - compiled
    """The samples joined to ``reach`` (M,) by runs of ``okk`` (M,) samples along the self-motion at one
    instant (a stop: the arm moves along its self-motion while the task waits); ``pred`` one source."""
    M = okk.shape[0]
    for j in range(M):
        out[j] = False
        pred[j] = -1
    for i in range(M):
        if not (reach[i] and okk[i]):
            continue
        for sgn in (1, -1):
            j = i
            for _ in range(M):
                if not okk[j]:
                    break
                if not out[j]:
                    out[j] = True
                    pred[j] = i
                j = j + sgn
                if closed:
                    j = j % M
                elif j < 0 or j >= M:
                    break
