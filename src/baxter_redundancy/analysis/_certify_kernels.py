"""Numba kernels of :mod:`baxter_redundancy.analysis.certify`: a real trigonometric polynomial
(tensor product of per-joint bases ``1, cos(m q), sin(m q)``), its value, gradient and Hessian at a
point, and the branch-and-bound box bound of the certificate.

The polynomial is stored flat: ``C`` (K,) in C order over the shape ``N`` (d,); joint ``j``'s basis
functions are ``kind[off[j] + t]`` (0 constant, 1 cosine, 2 sine) of frequency ``freq[off[j] + t]``.
The value and derivatives are a nested contraction, last axis first: ``3 K`` multiply-adds for the
first axis and much less for the rest, with the derivatives carried along (slots: value, d/dq_a,
d2/dq_a dq_b for a <= b).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _basis(q, j, N, off, kind, freq, b):  # pragma: no cover - compiled
    """b[r, t] = the r-th derivative (r = 0..3) of joint j's basis function t at q."""
    for t in range(N[j]):
        k = kind[off[j] + t]
        m = freq[off[j] + t]
        if k == 0:
            b[0, t] = 1.0
            b[1, t] = 0.0
            b[2, t] = 0.0
            b[3, t] = 0.0
        else:
            c = np.cos(m * q)
            s = np.sin(m * q)
            if k == 1:
                b[0, t] = c
                b[1, t] = -m * s
                b[2, t] = -m * m * c
                b[3, t] = m * m * m * s
            else:
                b[0, t] = s
                b[1, t] = m * c
                b[2, t] = -m * m * s
                b[3, t] = -m * m * m * c


def slot_tables(d: int, order: int) -> tuple[list[tuple[int, ...]], tuple[np.ndarray, ...]]:
    """The derivative slots (sorted multi-indices of total order <= ``order``) and the contraction plan.

    Contracting axis j, slot alpha (over axes < j) spawns alpha + (j,) * r with the basis's r-th
    derivative, for r = 0 .. order - |alpha|.

    Returns:
        slots: the multi-indices, slot 0 the value; and (start (d + 1,), src, r, dst) int arrays: the
        operations of stage j are ``start[j]:start[j + 1]``.
    """
    slots: list[tuple[int, ...]] = [()]
    index = {(): 0}
    start, src, rr, dst = [0], [], [], []
    current = [()]
    for j in range(d):
        nxt = []
        for alpha in current:
            for r in range(order - len(alpha) + 1):
                beta = alpha + (j,) * r
                if beta not in index:
                    index[beta] = len(slots)
                    slots.append(beta)
                src.append(index[alpha])
                rr.append(r)
                dst.append(index[beta])
                nxt.append(beta)
        current = nxt
        start.append(len(src))
    arr = (
        np.array(start, np.int64),
        np.array(src, np.int64),
        np.array(rr, np.int64),
        np.array(dst, np.int64),
    )
    return slots, arr


def workspace(N: np.ndarray, order: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Two work buffers for :func:`taylor` of the shape ``N`` (d,)."""
    d = len(N)
    nslot = len(slot_tables(d, order)[0])
    R = int(np.prod(N)) // int(N[0])
    return np.empty((nslot, R)), np.empty((nslot, R))


@njit(cache=True)
def _axpy(dst, a, x, lo, n):  # pragma: no cover - compiled
    for r in range(n):
        dst[r] += a * x[lo + r]


@njit(cache=True)
def taylor(C, N, off, kind, freq, q, start, src, rr, dst, wa, wb):  # pragma: no cover - compiled
    """All the derivatives of the polynomial at q (d,) listed by a plan of :func:`slot_tables`.

    The first axis is contracted first (contiguous slices: the inner loops vectorise); ``wa`` and
    ``wb`` are work buffers (nslot, K / N[0]).

    Returns:
        out (nslot,): the derivative of each slot (slot 0: the value).
    """
    d = N.size
    nslot = wa.shape[0]
    nb = 0
    for j in range(d):
        nb = max(nb, N[j])
    b = np.empty((4, nb))
    R = C.size
    a_buf = wa
    b_buf = wb
    for j in range(d):
        n = N[j]
        Rn = R // n
        _basis(q[j], j, N, off, kind, freq, b)
        for o in range(start[j], start[j + 1]):
            b_buf[dst[o], :Rn] = 0.0
        for o in range(start[j], start[j + 1]):
            s = src[o]
            r = rr[o]
            row = b_buf[dst[o]]
            if j == 0:
                for t in range(n):
                    _axpy(row, b[r, t], C, t * Rn, Rn)
            else:
                x = a_buf[s]
                for t in range(n):
                    _axpy(row, b[r, t], x, t * Rn, Rn)
        a_buf, b_buf = b_buf, a_buf
        R = Rn
    out = np.zeros(nslot)
    for o in range(start[d - 1], start[d]):
        out[dst[o]] = a_buf[dst[o], 0]
    return out


@njit(cache=True)
def _bound_one(C, N, off, kind, freq, plan, T3, T4, S, lo, hi, e0, gamma, out, wa, wb):  # pragma: no cover
    """Upper bound of the polynomial on the box [lo, hi] (d,), its centre value and a split axis.

    ``plan`` = (start, src, rr, dst, gi (d,), hi2 (d, d), ti (d, d, d)): the third-order contraction
    plan and the slots of the gradient, Hessian and third derivatives. With the centre c, the
    half-widths h and the centre's value f, gradient g, Hessian H and third derivatives D3, the
    polynomial on the box is at most

        f + Q + min(sum T3_ijk h_i h_j h_k / 6,  sum |D3_ijk| h_i h_j h_k / 6 + sum T4_ijkl h^4 / 24),

    (Taylor with the third- or the fourth-order remainder; T3, T4 global bounds of the third and
    fourth derivatives), where Q >= max_{|delta_i| <= h_i} g.delta + delta^T H delta / 2 is the smallest
    of three bounds of the quadratic: (a) per axis exactly (1-D) plus |H_ij| h_i h_j off the diagonal;
    (b) with s = max(0, lambda_max(H)) + eps, g^T (sI - H)^-1 g / 2 + s |h|^2 / 2 (the unconstrained
    maximum of the shifted, negative definite quadratic); (c) the shifted quadratic phi's tangent
    plane at an approximate maximiser x over the box (coordinate ascent), maximised over the box:
    phi(x) + sum_i (|phi'_i(x)| h_i - phi'_i(x) x_i), plus s |h|^2 / 2 (exact for the box when x is
    phi's maximiser over it). Rounding: the centre derivatives err by at
    most ``gamma`` times S[r] (the sums of |coefficient| times the derivative factors), added with
    the box's h, plus ``e0``; the final sum is enlarged relatively (see :mod:`..certify`).

    out[0] = centre value, out[1] = upper bound, out[2] = the axis whose share of the bound is largest.
    """
    start, src, rr, dst, gi, hi2, ti = plan
    S1, S2, S3 = S
    d = N.size
    c = np.empty(d)
    h = np.empty(d)
    for i in range(d):
        c[i] = 0.5 * (lo[i] + hi[i])
        # half-width rounded up so that [c - h, c + h] contains [lo, hi] despite the rounding of c
        h[i] = max(hi[i] - c[i], c[i] - lo[i]) * (1.0 + 4.5e-16) + 5e-324
    v = taylor(C, N, off, kind, freq, c, start, src, rr, dst, wa, wb)
    f = v[0]
    H = np.empty((d, d))
    g = np.empty(d)
    for i in range(d):
        g[i] = v[gi[i]]
        for j in range(d):
            H[i, j] = v[hi2[i, j]]
    share = np.zeros(d)
    qa = 0.0
    for i in range(d):
        Hii = H[i, i]
        ag = abs(g[i])
        if Hii < 0.0 and ag < -Hii * h[i]:
            t = ag * ag / (-2.0 * Hii)
        else:
            t = ag * h[i] + 0.5 * Hii * h[i] * h[i]
        qa += t
        share[i] += ag * h[i]
        for j in range(d):
            if j != i:
                qa += 0.5 * abs(H[i, j]) * h[i] * h[j]
                share[i] += abs(H[i, j]) * h[i] * h[j]
    # (b) the shifted quadratic; eps covers eigh's backward error (about d * 1e-16 * |H|)
    hn = 0.0
    for i in range(d):
        for j in range(d):
            hn += H[i, j] * H[i, j]
    hn = np.sqrt(hn)
    lam, V = np.linalg.eigh(H)
    s = max(0.0, lam[d - 1]) + 1e-10 * hn + 1e-300
    qb = 0.0
    for k in range(d):
        pk = 0.0
        for i in range(d):
            pk += V[i, k] * g[i]
        qb += pk * pk / (s - lam[k])
    qb *= 0.5 * (1.0 + 1e-10)
    hh = 0.0
    for i in range(d):
        hh += h[i] * h[i]
    qb += 0.5 * s * hh
    # (c) the concave part phi = g.delta + delta^T (H - sI) delta / 2 maximised over the box by
    # coordinate ascent from the clipped unconstrained maximiser, then bounded by its tangent plane
    # at that point (phi concave: phi(delta) <= phi(x) + grad phi(x).(delta - x) for every delta)
    x = np.empty(d)
    for i in range(d):
        t = 0.0
        for k in range(d):
            pk = 0.0
            for j in range(d):
                pk += V[j, k] * g[j]
            t += V[i, k] * pk / (s - lam[k])
        x[i] = min(max(t, -h[i]), h[i])
    for _sweep in range(6):
        for i in range(d):
            gr = g[i] - s * x[i]
            for j in range(d):
                gr += H[i, j] * x[j]
            x[i] = min(max(x[i] + gr / (s - H[i, i]), -h[i]), h[i])
    phi = 0.0
    lin = 0.0
    scale = s * hh
    for i in range(d):
        gr = g[i] - s * x[i]
        xh = 0.0
        for j in range(d):
            gr += H[i, j] * x[j]
            xh += H[i, j] * x[j]
            scale += abs(H[i, j]) * h[i] * h[j]
        phi += g[i] * x[i] + 0.5 * (xh - s * x[i]) * x[i]
        lin += abs(gr) * h[i] - gr * x[i]
        scale += abs(g[i]) * h[i]
    qc = phi + lin + 0.5 * s * hh + 1e-12 * scale  # the last term: the rounding of these sums
    quad = min(qa, qb, qc)
    cub3 = 0.0  # global third-derivative remainder
    cub = 0.0  # local third derivatives
    e3 = 0.0
    for i in range(d):
        for j in range(d):
            for k in range(d):
                hhh = h[i] * h[j] * h[k]
                cub3 += T3[i, j, k] * hhh
                cub += abs(v[ti[i, j, k]]) * hhh
                e3 += S3[i, j, k] * hhh
                share[i] += abs(v[ti[i, j, k]]) * hhh / 2.0
    q4 = 0.0
    for i in range(d):
        for j in range(d):
            for k in range(d):
                for m in range(d):
                    t = T4[i, j, k, m] * h[i] * h[j] * h[k] * h[m]
                    q4 += t
                    share[i] += t / 6.0
    rem = min(cub3 / 6.0, (cub + gamma * e3) / 6.0 + q4 / 24.0)
    err = e0
    for i in range(d):
        err += gamma * S1[i] * h[i]
        for j in range(d):
            err += 0.5 * gamma * S2[i, j] * h[i] * h[j]
    # every term above is a sum of at most ~1000 float operations on non-negative numbers or
    # bounded by them: a relative enlargement of 1e-12 covers their rounding
    U = (f + quad + rem + err) + 1e-12 * (abs(f) + abs(quad) + rem + err)
    best = 0
    for i in range(d):
        if share[i] > share[best]:
            best = i
    out[0] = f
    out[1] = U
    out[2] = best


@njit(cache=True, parallel=True)
def bound_boxes(C, N, off, kind, freq, plan, T3, T4, S, LO, HI, e0, gamma):  # pragma: no cover
    """Centre value, upper bound and split axis of each box [LO[b], HI[b]] (B, d): (B, 3), in parallel."""
    B = LO.shape[0]
    out = np.empty((B, 3))
    nslot = plan[3].max() + 1
    R = C.size // N[0]
    nchunk = min(B, 64)
    for ch in prange(nchunk):
        wa = np.empty((nslot, R))
        wb = np.empty((nslot, R))
        for b in range(ch * B // nchunk, (ch + 1) * B // nchunk):
            _bound_one(C, N, off, kind, freq, plan, T3, T4, S, LO[b], HI[b], e0, gamma, out[b], wa, wb)
    return out


@njit(cache=True)
def _grid_max(G, gshape, X, lo, hi, ilo, ihi):  # pragma: no cover - compiled
    """Largest stored grid value over the vertices of the grid cells that meet the box [lo, hi] (d,).

    ``X`` (d, nmax): the grid coordinates per axis (increasing, the first ``gshape[a]`` entries used).
    The vertex range of axis a is the smallest ``[i, j]`` with ``X[a, i] <= lo[a]`` and
    ``X[a, j] >= hi[a]`` (exact float comparisons: the cells between consecutive stored coordinates
    cover the box). ``ilo``, ``ihi`` (d,) are work arrays.
    """
    d = gshape.size
    for a in range(d):
        n = gshape[a]
        if n == 1:
            ilo[a] = 0
            ihi[a] = 0
            continue
        x0 = X[a, 0]
        dx = (X[a, n - 1] - x0) / (n - 1)
        i = int(np.floor((lo[a] - x0) / dx))
        i = min(max(i, 0), n - 1)
        while i > 0 and X[a, i] > lo[a]:
            i -= 1
        while i + 1 < n and X[a, i + 1] <= lo[a]:
            i += 1
        j = int(np.ceil((hi[a] - x0) / dx))
        j = min(max(j, i), n - 1)
        while j + 1 < n and X[a, j] < hi[a]:
            j += 1
        while j > i and X[a, j - 1] >= hi[a]:
            j -= 1
        ilo[a] = i
        ihi[a] = j
    # strides (C order) and an odometer over the first d - 1 axes; the last axis is a contiguous run
    best = -np.inf
    idx = ilo.copy()
    last = d - 1
    while True:
        base = 0
        for a in range(last):
            base = base * gshape[a] + idx[a]
        base = base * gshape[last]
        for t in range(ilo[last], ihi[last] + 1):
            v = G[base + t]
            if v > best:
                best = v
        a = last - 1
        while a >= 0:
            idx[a] += 1
            if idx[a] <= ihi[a]:
                break
            idx[a] = ilo[a]
            a -= 1
        if a < 0:
            break
    return best


@njit(cache=True, parallel=True)
def bound_boxes_grid(C, N, off, kind, freq, plan, T3, T4, S, LO, HI, e0, gamma, G, gshape, X, gadd, M2, L):
    """:func:`bound_boxes` with a second bound from a precomputed grid of values; (B, 3).

    Grid bound of a box: the largest grid value over the vertices of the cells meeting it plus
    ``gadd`` (the curvature term sum_a M2_a dx_a^2 / 8 and the margins, see :mod:`..certify`). If it
    is below ``L`` (the incumbent) the box is dropped without the Taylor bound (out[0] = -inf, the
    split axis the one with the largest M2_a h_a^2); otherwise the bound is the smaller of the two.
    """
    B = LO.shape[0]
    out = np.empty((B, 3))
    nslot = plan[3].max() + 1
    R = C.size // N[0]
    d = N.size
    nchunk = min(B, 64)
    for ch in prange(nchunk):
        wa = np.empty((nslot, R))
        wb = np.empty((nslot, R))
        ilo = np.empty(d, np.int64)
        ihi = np.empty(d, np.int64)
        for b in range(ch * B // nchunk, (ch + 1) * B // nchunk):
            gb = _grid_max(G, gshape, X, LO[b], HI[b], ilo, ihi) + gadd
            if gb < L:
                ax = 0
                sc = -1.0
                for a in range(d):
                    hh = HI[b, a] - LO[b, a]
                    t = M2[a] * hh * hh
                    if t > sc:
                        sc = t
                        ax = a
                out[b, 0] = -np.inf
                out[b, 1] = gb
                out[b, 2] = ax
            else:
                _bound_one(C, N, off, kind, freq, plan, T3, T4, S, LO[b], HI[b], e0, gamma, out[b], wa, wb)
                if gb < out[b, 1]:
                    out[b, 1] = gb
    return out


@njit(cache=True, parallel=True)
def values(C, N, off, kind, freq, start, src, rr, dst, Q):  # pragma: no cover - compiled
    """Polynomial values at the points Q (M, d), in parallel (``start, src, rr, dst``: an order-0 plan)."""
    M = Q.shape[0]
    out = np.empty(M)
    R = C.size // N[0]
    nchunk = min(M, 64)
    for ch in prange(nchunk):
        wa = np.empty((1, R))
        wb = np.empty((1, R))
        for i in range(ch * M // nchunk, (ch + 1) * M // nchunk):
            out[i] = taylor(C, N, off, kind, freq, Q[i], start, src, rr, dst, wa, wb)[0]
    return out
