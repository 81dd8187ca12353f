"""The batched manipulability kernel for 7-joint chains (the search's hot loop).

It computes the same quantity as :func:`state_many` (Yoshikawa's 6D w of the
geometric Jacobian) with the same chain step (modified DH, or the placement form of
a general chain: the two kernel-table forms of :mod:`._kernels`) and the same
Gram-Schmidt determinant, rearranged so that LLVM vectorises it across configurations:

* w does not depend on theta_1 or theta_7 (joint 1 turns the whole arm rigidly,
  joint 7 spins frame {7} about its own axis: neither changes the joint axes
  relative to one another; true of any serial chain), so only joints 2-6 are evaluated;
* w does not depend on the reference point of the Jacobian (changing it multiplies
  J by a block-triangular matrix of determinant 1), so the origin of frame {7} is
  used, which needs no tool transform;
* sine and cosine are evaluated by a branch-free polynomial (below) instead of
  the C library, so the loop body is straight-line code;
* everything lives in scalars: the loop body has no arrays, calls or branches.

The test-suite checks this kernel against the general one to the larger of 1e-12
relative and 10 eps times the condition number of J (two correct methods differ
by about eps * cond(J) near a singularity).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from baxter_redundancy import _numba_cache
from baxter_redundancy.kinematics import _kernels
from baxter_redundancy.kinematics._kernels import reduce_angle

_numba_cache.drop_stale(__file__, _kernels)

# Three-part Cody-Waite split of pi/2 (computed from 80 digits of pi): _PIO2_HI and
# _PIO2_MID have at most 33 significant bits, so k * _PIO2_HI and k * _PIO2_MID are
# exact for |k| < 2^20, and hi + mid + lo equals pi/2 to about 1e-37.
_PIO2_HI = 1.5707963267341256
_PIO2_MID = 6.077100506303966e-11
_PIO2_LO = 2.0222662487959506e-21
_TWO_OVER_PI = 2.0 / math.pi

# Taylor coefficients 1/n! with alternating signs; on |r| <= pi/4 the first
# omitted term is below 1e-19, a fraction of an ulp.
_S3, _S5, _S7, _S9 = -1 / 6, 1 / 120, -1 / 5040, 1 / 362880
_S11, _S13, _S15, _S17 = -1 / 39916800, 1 / 6227020800, -1 / 1307674368000, 1 / 355687428096000
_C2, _C4, _C6, _C8 = -1 / 2, 1 / 24, -1 / 720, 1 / 40320
_C10, _C12, _C14, _C16 = -1 / 3628800, 1 / 479001600, -1 / 87178291200, 1 / 20922789888000
_C18 = -1 / 6402373705728000


@njit(cache=True, inline="always")
def sincos(x):  # pragma: no cover - compiled
    """(sin x, cos x) to about 1 ulp for |x| < 1e5, branch-free (vectorisable).

    Larger arguments must be reduced first (:func:`reduce_angle`): the three-part
    Cody-Waite reduction is exact only while ``k * _PIO2_HI`` is.
    """
    k = np.rint(x * _TWO_OVER_PI)
    r = ((x - k * _PIO2_HI) - k * _PIO2_MID) - k * _PIO2_LO
    r2 = r * r
    s = r + r * r2 * (
        _S3 + r2 * (_S5 + r2 * (_S7 + r2 * (_S9 + r2 * (_S11 + r2 * (_S13 + r2 * (_S15 + r2 * _S17))))))
    )
    c = 1.0 + r2 * (
        _C2
        + r2
        * (_C4 + r2 * (_C6 + r2 * (_C8 + r2 * (_C10 + r2 * (_C12 + r2 * (_C14 + r2 * (_C16 + r2 * _C18)))))))
    )
    # Quadrant selection by exact arithmetic with 0/1 factors (no branches, so
    # LLVM vectorises the loops that call this): x * 1 = x and x * 0 = 0 exactly.
    quad = k - 4.0 * np.floor(k * 0.25)  # 0, 1, 2, 3
    odd = quad - 2.0 * np.floor(quad * 0.5)  # 1 in quadrants 1 and 3
    even = 1.0 - odd
    sv = s * even + c * odd
    cv = c * even + s * odd
    sin_x = sv * (1.0 - 2.0 * np.floor(quad * 0.5))  # negative in quadrants 2, 3
    qc = quad + 1.0
    qc = qc - 4.0 * np.floor(qc * 0.25)
    cos_x = cv * (1.0 - 2.0 * np.floor(qc * 0.5))  # negative in quadrants 1, 2
    return sin_x, cos_x


@njit(cache=True, inline="always")
def _step(R, p, ca, sa, a, d, ct, st):  # pragma: no cover - compiled
    """One modified-DH step on scalars; same formulas as frames_one."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    m0 = r01 * ca + r02 * sa
    m1 = r11 * ca + r12 * sa
    m2 = r21 * ca + r22 * sa
    n0 = r02 * ca - r01 * sa
    n1 = r12 * ca - r11 * sa
    n2 = r22 * ca - r21 * sa
    R2 = (
        r00 * ct + m0 * st,
        -r00 * st + m0 * ct,
        n0,
        r10 * ct + m1 * st,
        -r10 * st + m1 * ct,
        n1,
        r20 * ct + m2 * st,
        -r20 * st + m2 * ct,
        n2,
    )
    p2 = (p[0] + r00 * a + n0 * d, p[1] + r10 * a + n1 * d, p[2] + r20 * a + n2 * d)
    return R2, p2


@njit(cache=True, inline="always")
def _column(R, o, p):  # pragma: no cover - compiled
    """Jacobian column [z x (p - o); z] of a joint with frame rotation R, origin o."""
    zx, zy, zz = R[2], R[5], R[8]
    rx, ry, rz = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    return (zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx, zx, zy, zz)


@njit(cache=True, inline="always")
def _dot7(u, v):  # pragma: no cover - compiled
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2] + u[3] * v[3] + u[4] * v[4] + u[5] * v[5] + u[6] * v[6]


@njit(cache=True, inline="always")
def _axpy7(s, u, v):  # pragma: no cover - compiled
    """v - s u."""
    return (
        v[0] - s * u[0],
        v[1] - s * u[1],
        v[2] - s * u[2],
        v[3] - s * u[3],
        v[4] - s * u[4],
        v[5] - s * u[5],
        v[6] - s * u[6],
    )


@njit(cache=True, inline="always")
def _unit7(v):  # pragma: no cover - compiled
    """(v / |v|, |v|); a zero vector stays zero."""
    nrm = _dot7(v, v) ** 0.5  # ** 0.5 (not sqrt) lets LLVM vectorise
    inv = 1.0 / max(nrm, 1e-300)
    return (
        (v[0] * inv, v[1] * inv, v[2] * inv, v[3] * inv, v[4] * inv, v[5] * inv, v[6] * inv),
        nrm,
    )


@njit(cache=True, inline="always")
def _row(dh, i):  # pragma: no cover - compiled
    """Row i of a DH table as a tuple (read once, before the hot loop)."""
    return (dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3], dh[i, 4])


@njit(cache=True, inline="always")
def _link(R, o, row, q):  # pragma: no cover - compiled
    st, ct = sincos(q + row[4])
    return _step(R, o, row[0], row[1], row[2], row[3], ct, st)


@njit(cache=True, inline="always")
def _prow(P, i):  # pragma: no cover - compiled
    """Row i of a placement table (n, 12) as a tuple (read once, before the hot loop)."""
    return (
        P[i, 0],
        P[i, 1],
        P[i, 2],
        P[i, 3],
        P[i, 4],
        P[i, 5],
        P[i, 6],
        P[i, 7],
        P[i, 8],
        P[i, 9],
        P[i, 10],
        P[i, 11],
    )


@njit(cache=True, inline="always")
def _plink(R, p, row, q):  # pragma: no cover - compiled
    """One placement step on scalars (F P RotZ(q)); same formulas as _kernels._placement_frames."""
    st, ct = sincos(q)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    a00, a01, a02, a10, a11, a12, a20, a21, a22, px, py, pz = row
    m00 = r00 * a00 + r01 * a10 + r02 * a20
    m01 = r00 * a01 + r01 * a11 + r02 * a21
    m10 = r10 * a00 + r11 * a10 + r12 * a20
    m11 = r10 * a01 + r11 * a11 + r12 * a21
    m20 = r20 * a00 + r21 * a10 + r22 * a20
    m21 = r20 * a01 + r21 * a11 + r22 * a21
    R2 = (
        m00 * ct + m01 * st,
        m01 * ct - m00 * st,
        r00 * a02 + r01 * a12 + r02 * a22,
        m10 * ct + m11 * st,
        m11 * ct - m10 * st,
        r10 * a02 + r11 * a12 + r12 * a22,
        m20 * ct + m21 * st,
        m21 * ct - m20 * st,
        r20 * a02 + r21 * a12 + r22 * a22,
    )
    p2 = (
        p[0] + r00 * px + r01 * py + r02 * pz,
        p[1] + r10 * px + r11 * py + r12 * pz,
        p[2] + r20 * px + r21 * py + r22 * pz,
    )
    return R2, p2


@njit(cache=True, inline="always")
def w7_full_scalar(q1, q2, q3, q4, q5, q6, q7, rows, tx, ty, tz):  # pragma: no cover - compiled
    """6D manipulability of a 7-joint chain at the tool point (tx, ty, tz) of frame {7}.

    ``rows`` holds the seven DH rows as tuples (see _row). Every joint is evaluated:
    this is the brute-force form.
    """
    d1, d2, d3, d4, d5, d6, d7 = rows
    eye = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    R1, o1 = _link(eye, (0.0, 0.0, 0.0), d1, q1)
    R2, o2 = _link(R1, o1, d2, q2)
    R3, o3 = _link(R2, o2, d3, q3)
    R4, o4 = _link(R3, o3, d4, q4)
    R5, o5 = _link(R4, o4, d5, q5)
    R6, o6 = _link(R5, o5, d6, q6)
    R7, o7 = _link(R6, o6, d7, q7)
    return _w_of_frames(R1, R2, R3, R4, R5, R6, R7, o1, o2, o3, o4, o5, o6, o7, tx, ty, tz)


@njit(cache=True, inline="always")
def w7_full_scalar_p(q1, q2, q3, q4, q5, q6, q7, rows, tx, ty, tz):  # pragma: no cover - compiled
    """As :func:`w7_full_scalar` for a placement chain: ``rows`` are seven _prow tuples."""
    d1, d2, d3, d4, d5, d6, d7 = rows
    eye = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    R1, o1 = _plink(eye, (0.0, 0.0, 0.0), d1, q1)
    R2, o2 = _plink(R1, o1, d2, q2)
    R3, o3 = _plink(R2, o2, d3, q3)
    R4, o4 = _plink(R3, o3, d4, q4)
    R5, o5 = _plink(R4, o4, d5, q5)
    R6, o6 = _plink(R5, o5, d6, q6)
    R7, o7 = _plink(R6, o6, d7, q7)
    return _w_of_frames(R1, R2, R3, R4, R5, R6, R7, o1, o2, o3, o4, o5, o6, o7, tx, ty, tz)


@njit(cache=True, inline="always")
def _w_of_frames(
    R1, R2, R3, R4, R5, R6, R7, o1, o2, o3, o4, o5, o6, o7, tx, ty, tz
):  # pragma: no cover - compiled
    """w of the Jacobian of joint frames (R_i, o_i) at the point (tx, ty, tz) of frame {7}."""
    p = (
        o7[0] + R7[0] * tx + R7[1] * ty + R7[2] * tz,
        o7[1] + R7[3] * tx + R7[4] * ty + R7[5] * tz,
        o7[2] + R7[6] * tx + R7[7] * ty + R7[8] * tz,
    )
    j1 = _column(R1, o1, p)
    j2 = _column(R2, o2, p)
    j3 = _column(R3, o3, p)
    j4 = _column(R4, o4, p)
    j5 = _column(R5, o5, p)
    j6 = _column(R6, o6, p)
    j7 = _column(R7, o7, p)
    # The six rows of J (each a 7-vector), then Gram-Schmidt as in gram_lower.
    a = (j1[0], j2[0], j3[0], j4[0], j5[0], j6[0], j7[0])
    b = (j1[1], j2[1], j3[1], j4[1], j5[1], j6[1], j7[1])
    c = (j1[2], j2[2], j3[2], j4[2], j5[2], j6[2], j7[2])
    d = (j1[3], j2[3], j3[3], j4[3], j5[3], j6[3], j7[3])
    e = (j1[4], j2[4], j3[4], j4[4], j5[4], j6[4], j7[4])
    f = (j1[5], j2[5], j3[5], j4[5], j5[5], j6[5], j7[5])
    ua, na = _unit7(a)
    b = _axpy7(_dot7(ua, b), ua, b)
    ub, nb = _unit7(b)
    c = _axpy7(_dot7(ua, c), ua, c)
    c = _axpy7(_dot7(ub, c), ub, c)
    uc, nc = _unit7(c)
    d = _axpy7(_dot7(ua, d), ua, d)
    d = _axpy7(_dot7(ub, d), ub, d)
    d = _axpy7(_dot7(uc, d), uc, d)
    ud, nd = _unit7(d)
    e = _axpy7(_dot7(ua, e), ua, e)
    e = _axpy7(_dot7(ub, e), ub, e)
    e = _axpy7(_dot7(uc, e), uc, e)
    e = _axpy7(_dot7(ud, e), ud, e)
    ue, ne = _unit7(e)
    f = _axpy7(_dot7(ua, f), ua, f)
    f = _axpy7(_dot7(ub, f), ub, f)
    f = _axpy7(_dot7(uc, f), uc, f)
    f = _axpy7(_dot7(ud, f), ud, f)
    f = _axpy7(_dot7(ue, f), ue, f)
    nf = _dot7(f, f) ** 0.5
    return na * nb * nc * nd * ne * nf


@njit(cache=True, inline="always")
def w7_scalar(q2, q3, q4, q5, q6, rows):  # pragma: no cover - compiled
    """The reduced form: w from joints 2-6 alone (theta_1 = theta_7 = 0, point o_7)."""
    return w7_full_scalar(0.0, q2, q3, q4, q5, q6, 0.0, rows, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always")
def w7_scalar_p(q2, q3, q4, q5, q6, rows):  # pragma: no cover - compiled
    """:func:`w7_scalar` for a placement chain (``rows``: seven _prow tuples)."""
    return w7_full_scalar_p(0.0, q2, q3, q4, q5, q6, 0.0, rows, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always")
def rows7(dh):  # pragma: no cover - compiled
    """The seven DH rows of a (7, 5) table as tuples (see _row)."""
    return (_row(dh, 0), _row(dh, 1), _row(dh, 2), _row(dh, 3), _row(dh, 4), _row(dh, 5), _row(dh, 6))


@njit(cache=True, inline="always")
def prows7(P):  # pragma: no cover - compiled
    """The seven rows of a (7, 12) placement table as tuples (see _prow)."""
    return (_prow(P, 0), _prow(P, 1), _prow(P, 2), _prow(P, 3), _prow(P, 4), _prow(P, 5), _prow(P, 6))


_BLOCK = 512


@njit(cache=True)
def w7_block(C, dh, tx, ty, tz, out):  # pragma: no cover - compiled
    """out[k] = w(C[:, k]) for joint columns C (7, B): the vectorised inner loop.

    C is column-major per joint (C[j, k] is joint j + 1 of configuration k) so the
    loads are contiguous; the loop body has no calls or branches.
    """
    if dh.shape[1] == _kernels.PLACEMENT_COLUMNS:
        prows = prows7(dh)
        for k in range(C.shape[1]):
            out[k] = w7_full_scalar_p(
                C[0, k], C[1, k], C[2, k], C[3, k], C[4, k], C[5, k], C[6, k], prows, tx, ty, tz
            )
        return
    rows = rows7(dh)
    for k in range(C.shape[1]):
        out[k] = w7_full_scalar(
            C[0, k], C[1, k], C[2, k], C[3, k], C[4, k], C[5, k], C[6, k], rows, tx, ty, tz
        )


@njit(cache=True, parallel=True)
def w7_many(Q, dh, tool_xyz, reduced, out):  # pragma: no cover - compiled
    """w of each row of Q (N, 7), in parallel blocks of vectorised loops.

    With ``reduced`` only joints 2-6 are read (the invariance of w to theta_1,
    theta_7 and to the reference point); otherwise all seven joints and the tool
    point ``tool_xyz`` (in frame {7}) are evaluated.
    """
    N = Q.shape[0]
    nblocks = (N + _BLOCK - 1) // _BLOCK
    tx, ty, tz = (0.0, 0.0, 0.0) if reduced else (tool_xyz[0], tool_xyz[1], tool_xyz[2])
    for blk in prange(nblocks):
        lo = blk * _BLOCK
        hi = min(N, lo + _BLOCK)
        C = np.empty((7, hi - lo))
        for j in range(7):
            skip = reduced and (j == 0 or j == 6)
            for k in range(hi - lo):
                C[j, k] = 0.0 if skip else reduce_angle(Q[lo + k, j])
        w7_block(C, dh, tx, ty, tz, out[lo:hi])
