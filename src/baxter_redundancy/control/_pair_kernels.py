"""Compiled users of a :class:`~baxter_redundancy.geometry.ProximityModel`'s pair rows.

Each kernel takes the model's compiled state (``ProximityModel.compiled``: the packed model, the
shared rows and their state key) and the state (q, t, the other arm's q and qdot), has the rows
computed by ``_distance_kernels.proximity_cached`` (once per state for all users of the model) and
reads them: :func:`clearance_pairs` and :func:`clearance_finish` (the
:class:`~baxter_redundancy.control.objectives.Clearance` soft-min and its gradient, numpy's ``expm1``
between them), :func:`damper_pairs` (a collision damper's active pairs and rows) and
:func:`closest_active` (the Maciejewski-Klein resolver's closest pair over its dampers) and :func:`qp_rows`
(every damper's rows of the QP resolver with the solver's bounds, in one call). The
arithmetic is that of the Python references beside them (``Clearance._one``,
``CollisionDamper.pairs`` / ``inequalities``, ``MaciejewskiKleinResolver`` without the compiled
path); ``tests/test_compiled_pairs.py`` compares them. A negative count is the proximity kernel's
error code (a non-finite input), raised in Python as ``ProximityModel.compute`` raises it.
"""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.experimental import structref
from numpy.typing import NDArray

from baxter_redundancy import _numba_cache
from baxter_redundancy.control._structref import StructRefOf, define
from baxter_redundancy.geometry import _distance_kernels as _dk
from baxter_redundancy.geometry._distance_kernels import NCOL, proximity_cached
from baxter_redundancy.kinematics import _kernels as _kin
from baxter_redundancy.robots import capsules as _capsules

_numba_cache.drop_stale(__file__, _dk, _kin, _capsules)

KIND_COL = NCOL + 2  # the kind column of a row (int64 bits)
N_KINDS = 4  # pair kinds 0..3 (geometry.proximity): the masks below have one entry per kind


@njit(cache=True, inline="always", error_model="numpy")
def _block_sum(a, lo, n):  # pragma: no cover - compiled
    """numpy's pairwise sum of a block of at most 128 values: 8 accumulators, then the rest in turn."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, error_model="numpy")
def pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    """``numpy.sum(a[lo:lo + n])`` of a float64 array in numpy's order, so that it is numpy's to the bit:
    blocks of up to 128 values (:func:`_block_sum`); a longer run is split in two (the first part a
    multiple of 8 long) and the halves' sums added, as numpy's recursion does (here with a stack)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    # the recursion's frames: start, length, whether the left half is done, the left half's sum
    fl = np.empty(64, dtype=np.int64)
    fn = np.empty(64, dtype=np.int64)
    fs = np.zeros(64, dtype=np.int64)
    fv = np.zeros(64)
    top = 0
    fl[0] = lo
    fn[0] = n
    fs[0] = 0
    while True:
        m = fn[top]
        if m > 128 and fs[top] == 0:  # descend into the left half
            h = m // 2
            h -= h % 8
            top += 1
            fl[top] = fl[top - 1]
            fn[top] = h
            fs[top] = 0
            continue
        r = _block_sum(a, fl[top], m) if m <= 128 else fv[top]
        # deliver r to the parents: a left half starts its right sibling, a right half completes its parent
        while True:
            top -= 1
            if top < 0:
                return r
            if fs[top] == 0:
                fs[top] = 1
                fv[top] = r
                h = fn[top] // 2
                h -= h % 8
                top += 1
                fl[top] = fl[top - 1] + h
                fn[top] = fn[top - 1] - h
                fs[top] = 0
                break
            r = fv[top] + r


@njit(cache=True, error_model="numpy")
def clearance_pairs(
    q, static, t, have, q_o, qd_o, influence, rows, key, beta, take, u, G
):  # pragma: no cover - compiled
    """The clearance soft-min's first half: ``u_k = min(beta (D - d_k), 700)`` (D = ``influence``) and
    ``G[k] = grad_k`` for the model's pairs of the kinds with ``take[kind] != 0``, in the model's order.

    Args:
        take: (N_KINDS,) 1.0 for the pair kinds taken. u: (P_max,) and G: (P_max, n) receive them.

    Returns:
        The number k of pairs taken, or the proximity kernel's negative code.
    """
    c = proximity_cached(q, static, t, have, q_o, qd_o, influence, rows, key)
    if c < 0:
        return c
    n = G.shape[1]
    iv = rows.view(np.int64)
    k = 0
    for r in range(c):
        if take[iv[r, KIND_COL]] != 0.0:
            u[k] = min(beta * (influence - rows[r, 0]), 700.0)
            for col in range(n):
                G[k, col] = rows[r, 1 + col]
            k += 1
    return k


@njit(cache=True, error_model="numpy")
def clearance_finish(k, u, e, G, beta, influence, weight, scratch, out):  # pragma: no cover - compiled
    """The soft-min's second half: with ``e = expm1(u)`` (numpy's, computed between the halves),
    ``S = 1 + sum(e - u)``, ``p = D - log(S) / beta`` (m) and ``xi = (e / S) @ G`` (m/rad), it adds
    ``weight * xi`` to ``out[:n]`` and ``weight * p`` to ``out[n]``.

    The arithmetic is the Python reference's (``Clearance._one``) to the bit on the machines tested:
    numpy's pairwise sum (:func:`pairwise_sum`), the C library's log, and the BLAS ``dgemv`` of numba's
    ``np.dot`` (the reference's ``@``). ``scratch`` (P_max,) is a work array.
    """
    n = out.shape[0] - 1
    for j in range(k):
        scratch[j] = e[j] - u[j]
    S = 1.0 + pairwise_sum(scratch, 0, k)
    val = influence - math.log(S) / beta
    if k > 0:
        w = np.empty(k)
        for j in range(k):
            w[j] = e[j] / S
        g = np.dot(w, G[:k])
        for col in range(n):
            out[col] += weight * g[col]
    else:
        for col in range(n):
            out[col] += weight * 0.0
    out[n] += weight * val


@njit(cache=True, error_model="numpy")
def damper_pairs(
    q, static, t, have, q_o, qd_o, influence, rows, key, take, d_i, res
):  # pragma: no cover - compiled
    """A damper's active pairs: those of its kinds (``take[kind] != 0``) with ``d < d_i``, in the model's order.

    Returns ``(d (k,), grad (k, n), ddt (k,))`` (new arrays); writes ``res`` (2,) = (the model's row
    count or the proximity kernel's negative code, the smallest d of the damper's kinds, active or not
    (inf: none)).
    """
    c = proximity_cached(q, static, t, have, q_o, qd_o, influence, rows, key)
    res[0] = c
    res[1] = np.inf
    n = 7
    if c < 0:
        return np.zeros(0), np.zeros((0, n)), np.zeros(0)
    iv = rows.view(np.int64)
    k = 0
    clear = np.inf
    for r in range(c):
        if take[iv[r, KIND_COL]] != 0.0:
            d = rows[r, 0]
            if d < clear:
                clear = d
            if d < d_i:
                k += 1
    d_out = np.empty(k)
    g_out = np.empty((k, n))
    ddt = np.empty(k)
    j = 0
    for r in range(c):
        if take[iv[r, KIND_COL]] != 0.0 and rows[r, 0] < d_i:
            d_out[j] = rows[r, 0]
            for col in range(n):
                g_out[j, col] = rows[r, 1 + col]
            ddt[j] = rows[r, 8]
            j += 1
    res[1] = clear
    return d_out, g_out, ddt


@njit(cache=True, error_model="numpy")
def damper_rows(
    q, static, t, have, q_o, qd_o, influence, rows, key, take, d_i, d_s, xi, res
):  # pragma: no cover - compiled
    """A damper's rows ``G qdot <= h``: ``G = -grad``, ``h = xi max(d - d_s, 0) / (d_i - d_s) + ddt`` over
    :func:`damper_pairs` (``res`` as there). Returns ``(G (k, n), h (k,))``."""
    d, g, ddt = damper_pairs(q, static, t, have, q_o, qd_o, influence, rows, key, take, d_i, res)
    k = d.shape[0]
    h = np.empty(k)
    for j in range(k):
        h[j] = xi * max(d[j] - d_s, 0.0) / (d_i - d_s) + ddt[j]
        for col in range(g.shape[1]):
            g[j, col] = -g[j, col]
    return g, h


@njit(cache=True, error_model="numpy")
def closest_active(
    q, static, t, have, q_o, qd_o, influence, rows, key, dampers, g, res
):  # pragma: no cover - compiled
    """The closest active pair over several dampers on one model (the Maciejewski-Klein step's pair).

    Args:
        dampers: (D, N_KINDS + 3): per damper, its kind mask then d_i, d_s, xi.
        g: (n,) receives the chosen pair's gradient dd/dq (m/rad).
        res: (4 + D,) receives (the row count or negative code, the chosen damper's index (-1: none),
            the chosen pair's d (m), its ddt (m/s)), then each damper's smallest d of its kinds (inf: none).

    The pair: the smallest ``d < d_i`` of each damper's kinds; on a tie the first pair of the first
    damper (as ``argmin`` over each damper's pairs, then a strict comparison across dampers).
    """
    c = proximity_cached(q, static, t, have, q_o, qd_o, influence, rows, key)
    res[0] = c
    res[1] = -1.0
    res[2] = np.inf
    res[3] = 0.0
    D = dampers.shape[0]
    for j in range(D):
        res[4 + j] = np.inf
    if c < 0:
        return
    iv = rows.view(np.int64)
    best = -1
    best_d = np.inf
    for j in range(D):
        d_i = dampers[j, N_KINDS]
        clear = np.inf
        for r in range(c):
            if dampers[j, iv[r, KIND_COL]] != 0.0:
                d = rows[r, 0]
                if d < clear:
                    clear = d
                if d < d_i and (best < 0 or d < best_d):
                    best = r
                    best_d = d
                    res[1] = j
        res[4 + j] = clear
    if best >= 0:
        res[2] = best_d
        res[3] = rows[best, 8]
        for col in range(g.shape[0]):
            g[col] = rows[best, 1 + col]


_V = types.float64[::1]
_M = types.float64[:, ::1]
_F = types.float64
# the state every kernel above starts with: q, static, t, have, q_o, qd_o, influence, rows, key
STATE_TYPES = (_V, _V, _F, types.boolean, _V, _V, _F, _M, _V)
_REST = {  # the dampers' kernels (the others run through PairsData: pairs_entries, _resolver_kernels)
    "damper_pairs": (_V, _F, _V),
    "damper_rows": (_V, _F, _F, _F, _V),
}


@functools.cache
def entry(name: str) -> Any:
    """The compiled entry of kernel ``name`` of this module for C-contiguous float64 arrays (no type
    dispatch per call: the caller passes exactly these types)."""
    kernel = globals()[name]
    return kernel.compile(STATE_TYPES + _REST[name])


# ---- one structref per user: the model's arrays and the user's own, unboxed as one argument ------
class PairsParams(NamedTuple):
    """What a compiled user of one model reads each step (packed once by :func:`pack_pairs`).

    Attributes:
        static, rows, key: ``ProximityModel.compiled`` (shared by the model's users).
        other: (15,) the other arm's q (7), qdot (7) and 1.0 if given (0.0: none).
        influence: the model's influence D (m).
        beta, take: the clearance soft-min's sharpness (1/m) and kind mask (N_KINDS,).
        u, e, scratch: (P_max,) and G (P_max, n): the soft-min's work arrays.
        table: (D, N_KINDS + 3) the Maciejewski-Klein resolver's dampers (kind mask, d_i, d_s, xi).
        work: (n + 3 + 4 + D,) its scratch: the pair's gradient, coef (3), then ``closest_active``'s res.
        lam_o2: its row damping lam_o^2 (m^2/rad^2).
    """

    static: np.ndarray
    rows: np.ndarray
    key: np.ndarray
    other: np.ndarray
    influence: float
    beta: float
    take: np.ndarray
    u: np.ndarray
    e: np.ndarray
    G: np.ndarray
    scratch: np.ndarray
    table: np.ndarray
    work: np.ndarray
    lam_o2: float


_P2D = ("rows", "G", "table")


@structref.register
class PairsDataType(StructRefOf):
    """The numba type of :class:`PairsData`: the fields of :class:`PairsParams`, typed."""


class PairsData(structref.StructRefProxy):
    """A compiled user's :class:`PairsParams` as one structref (opaque from Python)."""


PAIRS_DATA = define(
    PairsParams,
    PairsDataType,
    PairsData,
    lambda name, ann: (_M if name in _P2D else _V) if ann is np.ndarray else _F,
)


@njit(cache=True)
def _pack_pairs(P):  # pragma: no cover - compiled
    d = structref.new(PAIRS_DATA)
    d.static = P.static
    d.rows = P.rows
    d.key = P.key
    d.other = P.other
    d.influence = P.influence
    d.beta = P.beta
    d.take = P.take
    d.u = P.u
    d.e = P.e
    d.G = P.G
    d.scratch = P.scratch
    d.table = P.table
    d.work = P.work
    d.lam_o2 = P.lam_o2
    return d


def pack_pairs(
    model: Any,
    *,
    beta: float = 1.0,
    take: NDArray[np.float64] | None = None,
    table: NDArray[np.float64] | None = None,
    lam_o2: float = 0.0,
) -> tuple[PairsParams, Any]:
    """The :class:`PairsParams` of a user of ``model`` (a ``ProximityModel``) and its structref (which
    shares the arrays: writes to ``params.other`` are seen by the kernels)."""
    static, rows, key = model.compiled
    pmax = rows.shape[0]
    tab = np.zeros((0, N_KINDS + 3)) if table is None else np.ascontiguousarray(table, dtype=np.float64)
    params = PairsParams(
        static=static,
        rows=rows,
        key=key,
        other=np.zeros(15),
        influence=float(model.influence),
        beta=float(beta),
        take=np.ones(N_KINDS) if take is None else np.ascontiguousarray(take, dtype=np.float64),
        u=np.zeros(pmax),
        e=np.zeros(pmax),
        G=np.zeros((pmax, 7)),
        scratch=np.zeros(pmax),
        table=tab,
        work=np.zeros(7 + 3 + 4 + tab.shape[0]),
        lam_o2=float(lam_o2),
    )
    return params, _pack_pairs(params)


def set_other(params: PairsParams, state: tuple[bool, NDArray[np.float64], NDArray[np.float64]]) -> None:
    """Copy a ``ProximityModel.other_state`` into ``params.other``."""
    have, qo, qdo = state
    o = params.other
    if have:
        o[:7] = qo
        o[7:14] = qdo
        o[14] = 1.0
    else:
        o[14] = 0.0


@njit(cache=True, error_model="numpy")
def soft_min_pairs(q, t, D):  # pragma: no cover - compiled
    """:func:`clearance_pairs` on a :class:`PairsData` D (u, G of D). Returns k or the negative code."""
    o = D.other
    return clearance_pairs(
        q, D.static, t, o[14] != 0.0, o[0:7], o[7:14], D.influence, D.rows, D.key, D.beta, D.take, D.u, D.G
    )


@njit(cache=True, error_model="numpy")
def soft_min_add(k, D, weight, out):  # pragma: no cover - compiled
    """:func:`clearance_finish` on a :class:`PairsData` D (``e`` of D holds numpy's expm1 of u[:k])."""
    clearance_finish(k, D.u, D.e, D.G, D.beta, D.influence, weight, D.scratch, out)


BIG = 1e20  # an infinite bound in the QP solver's arrays (control.resolvers.qp.BIG)


@njit(cache=True, error_model="numpy")
def qp_rows(q, t, D, lo, hi, G, h, bu, bl):  # pragma: no cover - compiled
    """Every collision damper's rows of a QP on one model, with the solver's bounds, in one call.

    The dampers are ``D.table``'s rows (kind mask, d_i, d_s, xi), in the resolver's order; each
    contributes :func:`damper_rows`' rows (its pairs of its kinds with ``d < d_i``, in the model's
    order: ``G = -grad``, ``h = xi max(d - d_s, 0) / (d_i - d_s) + ddt``, the same arithmetic),
    one after the other, as ``QPResolver`` stacks the dampers' ``inequalities``.

    Args:
        q, t: the state (the other arm's in ``D.other``). lo, hi: the joint box (n,).
        G: (R_max, n) and h (R_max,) receive the rows. bu, bl: (n + R_max,) receive DAQP's bounds:
            the box ``min(hi, BIG)``, ``max(lo, -BIG)``, then ``min(h, BIG)`` and ``-BIG`` per row.

    Returns:
        The number k of rows, or the proximity kernel's negative code. ``D.work[1 + j]``: damper j's
        smallest d of its kinds, active or not (inf: none).
    """
    o = D.other
    rows = D.rows
    c = proximity_cached(q, D.static, t, o[14] != 0.0, o[0:7], o[7:14], D.influence, rows, D.key)
    res = D.work
    tab = D.table
    nd = tab.shape[0]
    res[0] = c
    for j in range(nd):
        res[1 + j] = np.inf
    if c < 0:
        return c
    n = lo.shape[0]
    for i in range(n):  # numpy's minimum / maximum (a NaN stays NaN)
        v = hi[i]
        bu[i] = BIG if v > BIG else v
        v = lo[i]
        bl[i] = -BIG if v < -BIG else v
    iv = rows.view(np.int64)
    k = 0
    for j in range(nd):
        d_i = tab[j, N_KINDS]
        d_s = tab[j, N_KINDS + 1]
        xi = tab[j, N_KINDS + 2]
        clear = np.inf
        for r in range(c):
            if tab[j, iv[r, KIND_COL]] != 0.0:
                d = rows[r, 0]
                if d < clear:
                    clear = d
                if d < d_i:
                    for col in range(n):
                        G[k, col] = -rows[r, 1 + col]
                    hk = xi * max(d - d_s, 0.0) / (d_i - d_s) + rows[r, 8]
                    h[k] = hk
                    bu[n + k] = BIG if hk > BIG else hk
                    bl[n + k] = -BIG
                    k += 1
        res[1 + j] = clear
    return k


@functools.cache
def qp_rows_entry() -> Any:
    """The compiled :func:`qp_rows` (q, t, D, lo, hi, G, h, bu, bl) for C-contiguous float64 arrays."""
    return qp_rows.compile((_V, _F, PAIRS_DATA, _V, _V, _M, _V, _V, _V))


@functools.cache
def pairs_entries() -> tuple[Any, Any]:
    """The compiled entries of :func:`soft_min_pairs` (q, t, D) and :func:`soft_min_add` (k, D, weight, out)."""
    return (
        soft_min_pairs.compile((_V, _F, PAIRS_DATA)),
        soft_min_add.compile((types.int64, PAIRS_DATA, _F, _V)),
    )
