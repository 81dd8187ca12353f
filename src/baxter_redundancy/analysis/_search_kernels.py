"""Numba kernels of the grid search: enumerate grid indices, evaluate w, reduce.

One call evaluates one *chunk*: a range of "prefix" indices of one offset's grid.
A prefix fixes every enumerated joint except the last two; for each prefix the
inner loop runs over the last two joints' values (from two precomputed columns
``qa``, ``qb`` of length ``L = n_a * n_b``), so the inner loop has contiguous
loads and no index arithmetic, and the prefix values (index decoding, gathers)
are hoisted out of it.

The maths is :func:`baxter_redundancy.kinematics._manipulability_kernels.w7_scalar` (never a copy):

* reduced mode: joints 2-6 are enumerated (prefix = joints 2, 3, 4; inner = 5, 6)
  and w is evaluated as ``w7_scalar(q2, ..., q6, rows)``;
* brute-force mode: all seven joints are enumerated (prefix = joints 1-5, inner =
  6, 7) and w is ``w7_full_scalar(q1, ..., q7, rows, tx, ty, tz)``: the Yoshikawa
  measure of the full 7-joint Jacobian at the tool point.

Reductions (all independent of how the chunk is split over threads, so results
are bit-identical on any machine and any number of threads or Dask workers):

* top-k largest and smallest w with their flat indices, in the total order
  (w, index) (ties go to the lower index);
* a weighted histogram on fixed bins ``[0, nbins / inv_width)`` (integer counts);
* per-joint maps: max and min of w for each grid value of each enumerated joint;
* per-block sums of w (blocks of a fixed number of prefixes) for the mean.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from baxter_redundancy._numba_cache import drop_stale
from baxter_redundancy.kinematics import _kernels, _manipulability_kernels
from baxter_redundancy.kinematics._kernels import PLACEMENT_COLUMNS

drop_stale(__file__, _manipulability_kernels, _kernels)

# Prefixes per block: fixed (never derived from the thread count) so that the
# floating-point block sums are the same on every machine.
PREFIXES_PER_BLOCK = 32


@njit(cache=True)
def _inner_reduced(q2, q3, q4, qa, qb, dh, buf):  # pragma: no cover - compiled
    """buf[t] = w(q2, q3, q4, qa[t], qb[t]): the vectorised inner loop (reduced).

    ``dh`` is either kernel-table form (:mod:`baxter_redundancy.kinematics._kernels`).
    """
    if dh.shape[1] == PLACEMENT_COLUMNS:
        prows = _manipulability_kernels.prows7(dh)
        for t in range(buf.shape[0]):
            buf[t] = _manipulability_kernels.w7_scalar_p(q2, q3, q4, qa[t], qb[t], prows)
        return
    rows = _manipulability_kernels.rows7(dh)
    for t in range(buf.shape[0]):
        buf[t] = _manipulability_kernels.w7_scalar(q2, q3, q4, qa[t], qb[t], rows)


@njit(cache=True)
def _inner_brute(q1, q2, q3, q4, q5, qa, qb, dh, tx, ty, tz, buf):  # pragma: no cover - compiled
    """buf[t] = w(q1, ..., q5, qa[t], qb[t]) at the tool point: the brute-force inner loop."""
    if dh.shape[1] == PLACEMENT_COLUMNS:
        prows = _manipulability_kernels.prows7(dh)
        for t in range(buf.shape[0]):
            buf[t] = _manipulability_kernels.w7_full_scalar_p(
                q1, q2, q3, q4, q5, qa[t], qb[t], prows, tx, ty, tz
            )
        return
    rows = _manipulability_kernels.rows7(dh)
    for t in range(buf.shape[0]):
        buf[t] = _manipulability_kernels.w7_full_scalar(q1, q2, q3, q4, q5, qa[t], qb[t], rows, tx, ty, tz)


@njit(cache=True)
def _insert_max(tw, ti, n, w, idx):  # pragma: no cover - compiled
    """Insert (w, idx) into the descending list tw/ti holding n entries (capacity k)."""
    k = tw.shape[0]
    pos = n if n < k else k - 1
    while pos > 0 and (tw[pos - 1] < w or (tw[pos - 1] == w and ti[pos - 1] > idx)):
        if pos < k:
            tw[pos] = tw[pos - 1]
            ti[pos] = ti[pos - 1]
        pos -= 1
    tw[pos] = w
    ti[pos] = idx
    return min(n + 1, k)


@njit(cache=True)
def _insert_min(tw, ti, n, w, idx):  # pragma: no cover - compiled
    """Insert (w, idx) into the ascending list tw/ti holding n entries (capacity k)."""
    k = tw.shape[0]
    pos = n if n < k else k - 1
    while pos > 0 and (tw[pos - 1] > w or (tw[pos - 1] == w and ti[pos - 1] > idx)):
        if pos < k:
            tw[pos] = tw[pos - 1]
            ti[pos] = ti[pos - 1]
        pos -= 1
    tw[pos] = w
    ti[pos] = idx
    return min(n + 1, k)


@njit(cache=True)
def _reduce(
    buf,
    na,
    nb,
    ja,
    jb,
    base,
    s,
    weight,
    inv_width,
    hist,
    jmax,
    jmin,
    tw_max,
    ti_max,
    nmax,
    tw_min,
    ti_min,
    nmin,
):  # pragma: no cover - compiled
    """Fold one inner block buf (na * nb,) into the running reductions."""
    nbins = hist.shape[0]
    k = tw_max.shape[0]
    pmax = -np.inf
    pmin = np.inf
    for ia in range(na):
        rmax = -np.inf
        rmin = np.inf
        o = ia * nb
        for ib in range(nb):
            w = buf[o + ib]
            s += w
            rmax = max(rmax, w)
            rmin = min(rmin, w)
            jmax[jb, ib] = max(jmax[jb, ib], w)
            jmin[jb, ib] = min(jmin[jb, ib], w)
        jmax[ja, ia] = max(jmax[ja, ia], rmax)
        jmin[ja, ia] = min(jmin[ja, ia], rmin)
        pmax = max(pmax, rmax)
        pmin = min(pmin, rmin)
    for t in range(buf.shape[0]):
        b = min(nbins - 1, max(0, int(buf[t] * inv_width)))
        hist[b] += weight
    if nmax < k or pmax > tw_max[k - 1]:
        for t in range(buf.shape[0]):
            w = buf[t]
            if nmax < k or w > tw_max[k - 1]:
                nmax = _insert_max(tw_max, ti_max, nmax, w, base + t)
    if nmin < k or pmin < tw_min[k - 1]:
        for t in range(buf.shape[0]):
            w = buf[t]
            if nmin < k or w < tw_min[k - 1]:
                nmin = _insert_min(tw_min, ti_min, nmin, w, base + t)
    return s, pmax, pmin, nmax, nmin


@njit(cache=True, parallel=True)
def grid_chunk(
    vals,  # (7, maxn) grid values of each joint (rad), this offset
    pre_joints,  # (P,) int64: enumerated prefix joints, slowest first
    pre_ns,  # (P,) int64: their counts
    ja,  # int: first inner joint
    jb,  # int: second inner joint (fastest)
    na,  # int
    nb,  # int
    plo,  # int: first prefix index of the chunk
    phi,  # int: one past the last
    dh,  # (7, 5) DH or (7, 12) placement kernel table
    brute,  # bool
    tool,  # (3,) tool point in frame {7} (brute force only)
    weight,  # int: configurations each evaluated one stands for
    inv_width,  # float: 1 / histogram bin width
    top_w_max,  # (nblk, k) out
    top_i_max,  # (nblk, k) out
    top_w_min,  # (nblk, k) out
    top_i_min,  # (nblk, k) out
    hist,  # (nthreads, nbins) int64 out, zeroed
    jmax,  # (nthreads, 7, maxn) out, filled with -inf
    jmin,  # (nthreads, 7, maxn) out, filled with +inf
    bsum,  # (nblk,) out
):  # pragma: no cover - compiled
    L = na * nb
    P = pre_joints.shape[0]
    k = top_w_max.shape[1]
    # Inner columns: qa[t], qb[t] for t = ia * nb + ib.
    qa = np.empty(L)
    qb = np.empty(L)
    for ia in range(na):
        for ib in range(nb):
            qa[ia * nb + ib] = vals[ja, ia]
            qb[ia * nb + ib] = vals[jb, ib]
    nprefix = phi - plo
    nblk = (nprefix + PREFIXES_PER_BLOCK - 1) // PREFIXES_PER_BLOCK
    tx = tool[0]
    ty = tool[1]
    tz = tool[2]
    for blk in prange(nblk):
        tid = numba.get_thread_id()
        buf = np.empty(L)
        digits = np.empty(P, dtype=np.int64)
        q = np.zeros(7)
        tw_max = top_w_max[blk]
        ti_max = top_i_max[blk]
        tw_min = top_w_min[blk]
        ti_min = top_i_min[blk]
        nmax = 0
        nmin = 0
        s = 0.0
        p0 = plo + blk * PREFIXES_PER_BLOCK
        p1 = min(phi, p0 + PREFIXES_PER_BLOCK)
        for p in range(p0, p1):
            # Decode the prefix (mixed radix, last prefix joint fastest).
            r = p
            for m in range(P - 1, -1, -1):
                digits[m] = r % pre_ns[m]
                r //= pre_ns[m]
            for m in range(P):
                q[pre_joints[m]] = vals[pre_joints[m], digits[m]]
            if brute:
                _inner_brute(q[0], q[1], q[2], q[3], q[4], qa, qb, dh, tx, ty, tz, buf)
            else:
                _inner_reduced(q[1], q[2], q[3], qa, qb, dh, buf)
            # Reductions over the inner block.
            s, pmax, pmin, nmax, nmin = _reduce(
                buf,
                na,
                nb,
                ja,
                jb,
                p * L,
                s,
                weight,
                inv_width,
                hist[tid],
                jmax[tid],
                jmin[tid],
                tw_max,
                ti_max,
                nmax,
                tw_min,
                ti_min,
                nmin,
            )
            for m in range(P):
                j = pre_joints[m]
                if pmax > jmax[tid, j, digits[m]]:
                    jmax[tid, j, digits[m]] = pmax
                if pmin < jmin[tid, j, digits[m]]:
                    jmin[tid, j, digits[m]] = pmin
        bsum[blk] = s
        for m in range(nmax, k):
            tw_max[m] = -np.inf
            ti_max[m] = -1
        for m in range(nmin, k):
            tw_min[m] = np.inf
            ti_min[m] = -1
