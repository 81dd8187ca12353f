"""Certified global extrema of the manipulability w over a joint box, for any arm.

The grid search (:mod:`.search`) is exact on its grid and refines the best cell, but proves nothing
between grid points. This module proves bounds: it returns an interval ``[lower, upper]`` that
contains the true maximum (or minimum) of w over the joint limits or a user's box, with the
posture that attains ``lower`` and a certificate of how the bound was obtained.

**The polynomial.** w^2 = det(J J^T) for the 6 x n geometric Jacobian J. Three facts make w^2 a small
trigonometric polynomial of the joint angles, with no assumption on the arm beyond a serial chain of
revolute joints (each joint: a constant placement, then a rotation about its local z):

1. *w does not depend on the reference point of J.* Moving the point from p to p' multiplies J on
   the left by X = [[I, [p - p']x], [0, I]] (det X = 1), so det(J J^T) = det(X J J^T X^T) is unchanged.
   Hence w is a function of the joint *axes* (the twists) only, and in particular it does not
   depend on the tool at all.
2. *Joint 1 never matters:* turning joint 1 turns every later axis rigidly, J -> blockdiag(R, R) J,
   which leaves det(J J^T) unchanged. *The last joint never matters either:* it moves no joint axis
   (its own axis is fixed under its own rotation), so by 1. w is independent of it whatever the tool
   (the tool point lying on the last axis is a special case, not a condition). Both are also checked
   numerically: the polynomial is fitted with those joints frozen and then compared with
   ``arm.manipulability`` at random configurations of *all* joints.
3. *Degree per joint.* Take the reference point on axis j and express J in the frame just before
   joint j's rotation. Columns i < j do not depend on q_j; columns i > j are rotated by Rz(q_j) (a
   degree-1 trigonometric factor per column); column j is invariant. By Cauchy-Binet,
   w^2 = sum_S det(J_S)^2 over the 6-column subsets S, and det(J_S) = det([A_S | Rz B_S]) =
   det([Rz^T A_S | B_S]), so its degree in q_j is at most min(|S n {<j}|, |S n {>j}|) <= min(j - 1,
   n - j, 3). Hence w^2 has degree at most ``D_j = 2 min(j - 1, n - j, 3)`` in q_j (joints counted
   from 1): (0, 2, 4, 6, 4, 2, 0) for 7 joints. (Baxter's actual degrees are lower, see below.)

So w^2 is *exactly* determined by its values on a grid of ``2 D_j + 1`` equispaced angles per joint
(no aliasing): :func:`manipulability_polynomial` samples w^2 there (``arm.jacobian`` and a 6 x 6
determinant, 26,325 configurations for 7 joints), takes the FFT, converts to the real basis
``1, cos(m q), sin(m q)`` and drops the frequencies whose total weight is below ``1e-13`` of the
whole (their weight is added to the error bound). On Baxter the per-joint degrees come out as
2, 4, 4, 4, 2 (joints 2-6; joint 6 has only even frequencies): 10,935 real coefficients.

**The bound on a box.** With centre c, half-widths h and the polynomial's value f, gradient g,
Hessian H and third derivatives D3 at c (all exact from the coefficients, by one nested contraction),
Taylor's theorem gives on the box

    P(c + delta) <= f + max_{|delta_i| <= h_i} (g.delta + delta^T H delta / 2)
                    + min(sum T_ijk h_i h_j h_k / 6,  sum |D3_ijk| h_i h_j h_k / 6 + sum T_ijkl h_i h_j h_k h_l / 24),

with ``T_ijk = sum_k |c_k| |k_i k_j k_l|`` and ``T_ijkl`` (complex Fourier coefficients c_k) global
bounds of the third and fourth derivatives. The quadratic's maximum is bounded by the smallest of (a)
each axis exactly in 1-D plus ``|H_ij| h_i h_j`` off the diagonal, (b) ``g^T (sI - H)^-1 g / 2 +
s |h|^2 / 2`` with ``s > lambda_max(H)``, ``s >= 0``, and (c) with the concave ``phi(delta) = g.delta +
delta^T (H - sI) delta / 2`` and any x in the box, ``phi(x) + sum_i (|phi'_i(x)| h_i - phi'_i(x) x_i) +
s |h|^2 / 2`` (phi lies below its tangent plane at x; x from coordinate ascent on phi over the box,
so (c) is the quadratic's exact maximum over the box near a maximum of P, where H is negative
definite and s ~ 0; (a) is only first-order tight there, (b) ignores the box).

**The grid bound** (:func:`_value_grid`) takes over on wide boxes, where the Taylor remainders are
large: P is evaluated once on a tensor grid over the (reduced) box, 2^25 points, and on any box
``P <= max over the vertices of the grid cells meeting the box + sum_a M2_a dx_a^2 / 8`` with
``M2_a = sum |C| m_a^2 >= |d^2 P / dq_a^2|`` (multilinear interpolation of the vertex values, whose
error is a sum of convex combinations of 1-D linear-interpolation errors). A box gets the smaller
of the two bounds; one the grid bound already prunes is not Taylor-evaluated. On Sawyer, the Taylor
bound alone splits every one of the 131,072 boxes of depth 17 (half-widths about 0.3 rad, where it
overestimates by about 0.1 a maximum of w^2 of 0.06).

Branch and bound keeps a best-first queue of boxes by this bound, splits the boxes on top
(512 at a time, bounded in parallel by numba on all cores) in two along the axis with the largest
share of the bound, and drops a box whose bound is below the best value found (a proved lower bound
of the maximum). It stops when ``sqrt(upper) <= (1 + rel_tol) sqrt(lower)``, upper the largest
bound still in the queue. The minimum is the same search on -P.

**The box is reduced first** (:func:`_reduce_box`): a joint range wider than P's period in that
joint (``2 pi / gcd`` of its frequencies) is cut to one period, and exact symmetries of the
coefficients (maps q -> q + pi, -q, pi - q per joint, checked on the coefficients, any residue added
to the upper bound) halve the box in a joint whose range they map onto itself. Each copy of the
maximum costs the search about as much as the first, so this divides the boxes by the number of
copies removed. At 1e-6 with the Taylor bound alone: Baxter 17,611 splits (43,179 without the reduction), Panda 19,027
(44,693), iiwa14 47,089 (155,295), xArm7 88,288 (353,155), Sawyer 363,602 (no exact symmetry); with
the grid bound and (c): Baxter 1,138, Panda 1,116, iiwa14 4,779, xArm7 9,950, Sawyer 23,570; CPU
seconds per arm in ``benchmarks/certify.json`` (``benchmarks/bench_certify.py``).

**Floating point.** Every bound is enlarged so that it holds for the computed numbers:

* coefficients: ``|P(q) - w(q)^2| <= eps_P`` for all q, where eps_P = sqrt(K) e_grid (Parseval:
  the coefficient error is the DFT of the grid-value errors) + the FFT's rounding + the dropped
  weight. ``e_grid``, the error of a float w^2 at a grid point, is estimated a posteriori as 10 x
  the largest difference between two independent float evaluations (the Jacobian at the tool point
  in the base frame and in the tool frame: equal w^2 in exact arithmetic), at least 64 ulp of the
  largest value. This is the one estimated, not proved, link of the chain; the tests check it
  against ``arm.manipulability`` at random configurations and against interval arithmetic.
* evaluation: computing f, g and H at c by the nested contraction errs by at most
  ``gamma sum |C| * (1, m_i, m_i m_j)`` with ``gamma = 2 u sum_j (N_j + 3 + m_j q_max)``
  (``u = 2^-53``; each of the d stages sums N_j products of basis values whose own error is
  ``(m q_max + 2) u``); this error times the box's h is added to each bound.
* the grid bound: each grid value errs by at most ``2 u sum_a (N_a + 3 + m_a max|x_a|) sum |C|``
  (the same argument at the grid's coordinates), added with eps, and the curvature term is
  computed from the largest float cell width enlarged by 1e-12; bound (c) adds 1e-12 of the sum of
  the absolute values of its terms.
* the bound's own sum: a relative enlargement of 1e-12 (about 100 operations on numbers of one
  sign each rounding by u), and half-widths rounded up so that the box ``c +- h`` contains
  ``[lo, hi]``; children split at a float midpoint share it, so the boxes cover the box exactly.

On Baxter the total margin is about 1e-13 of w^2, far below the 1e-6 tolerance.

**The minimum** is 0 wherever a singularity lies in the box. A singular configuration is certified
by a verified root of ``J(q)^T u = 0, |u| = 1``: two joints and u (8 unknowns) solve 8 equations
with the other joints held at floats, by the Krawczyk test in interval arithmetic (mpmath ``iv``):
if ``K(X) = x - Y F(x) + (I - Y F'(X)) (X - x)`` lies inside the interval vector X, then X holds
exactly one root (Krawczyk 1969, Moore). The entries of J are multi-affine in (cos q_j, sin q_j),
so J itself is fitted exactly on a 3-point grid per joint and evaluated in intervals, with every
coefficient widened by its error bound. Over a box without a singularity, :func:`certify_min`
certifies the minimum of w itself by the branch and bound.

Example:
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.analysis.certify import certify_max
    >>> r = certify_max(br.baxter.left_arm())  # doctest: +SKIP
    >>> round(r.lower, 6), r.upper / r.lower - 1 < 1e-6  # doctest: +SKIP
    (0.140135, True)
"""

from __future__ import annotations

import contextlib
import functools
import heapq
import itertools
import math
import time
import weakref
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.analysis import _certify_kernels as _K
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.robots.arm import Arm

__all__ = [
    "Certificate",
    "CertifiedExtreme",
    "CertifiedJointMap",
    "ManipulabilityPolynomial",
    "SingularityCertificate",
    "certified_joint_map",
    "certify_max",
    "certify_min",
    "degree_bounds",
    "manipulability_polynomial",
    "verify_singularity",
]

U = 2.0**-53  # unit roundoff of float64
DROP = 1e-13  # frequencies whose weight is below this share of the whole are dropped (into the margin)
DEFAULT_MAX_BOXES = (
    2_000_000  # a search that needs more is refused (about 300 B a queued box), not left running
)
BATCH = 512  # boxes split per parallel kernel call


# --------------------------------------------------------------------------- the polynomial
def degree_bounds(n: int) -> tuple[int, ...]:
    """A-priori degree of w^2 in each joint of an n-joint arm: ``2 min(j - 1, n - j, 3)`` (j from 1).

    See the module docstring (fact 3); joints 1 and n get 0 (fact 2).
    """
    if n < 6:
        raise InputError(f"w^2 = det(J J^T) of a 6 x n Jacobian needs n >= 6 joints, got {n}")
    return tuple(2 * min(j, n - 1 - j, 3) for j in range(n))


@dataclass(frozen=True, eq=False)
class ManipulabilityPolynomial:
    """w^2 of one arm as a real trigonometric polynomial in its active joints.

    Attributes:
        joints: the active joints (0-based) in storage order (largest basis first), (d,).
        shape: basis size per active joint, (d,).
        coef: real coefficients, flat over ``shape`` (K,).
        off, kind, freq: the basis tables of the kernels (kind 0 constant, 1 cos, 2 sin).
        T3, T4: global third- and fourth-derivative bounds ``T_ijk``, ``T_ijkl`` (d, ..., d), storage order.
        S0, S1, S2, S3: ``sum |coef|`` times 1, m_i, m_i m_j, m_i m_j m_k: the evaluation error's scale.
        gamma: relative evaluation error factor (see the module docstring).
        eps: ``|P(q) - w(q)^2| <= eps`` for every q (coefficient error plus dropped weight).
        degree_bound: a-priori degree per joint (n,); degree: the degree kept per joint (n,).
        residual: largest ``|P - w^2|`` at the random verification configurations.
        grid_error: the estimated error of one grid value of w^2.
        seconds: time to build it.
    """

    joints: tuple[int, ...]
    shape: NDArray[np.int64]
    coef: NDArray[np.float64]
    off: NDArray[np.int64]
    kind: NDArray[np.int64]
    freq: NDArray[np.float64]
    T3: NDArray[np.float64]
    T4: NDArray[np.float64]
    S0: float
    S1: NDArray[np.float64]
    S2: NDArray[np.float64]
    S3: NDArray[np.float64]
    gamma: float
    eps: float
    degree_bound: tuple[int, ...]
    degree: tuple[int, ...]
    n: int
    residual: float
    grid_error: float
    seconds: float

    @property
    def plan(self) -> tuple[NDArray[np.int64], ...]:
        """The kernels' third-order contraction plan and the slots of g, H and the third derivatives."""
        return _plan(len(self.joints), 3)

    @property
    def terms(self) -> int:
        """Number of real coefficients K."""
        return int(self.coef.size)

    def reduce(self, q: ArrayLike) -> NDArray[np.float64]:
        """The active joints of q (..., n), in storage order: (..., d)."""
        Q = np.asarray(q, dtype=np.float64)
        return np.ascontiguousarray(Q[..., list(self.joints)])

    def __call__(self, q: ArrayLike) -> NDArray[np.float64]:
        """P(q) (the model of w^2) at configurations q (..., n) (rad), shape (...)."""
        Q = self.reduce(q)
        batch = Q.shape[:-1]
        v = _K.values(
            self.coef, self.shape, self.off, self.kind, self.freq, *_plan(len(self.joints), 0)[:4],
            Q.reshape(-1, len(self.joints)),
        )  # fmt: skip
        return v.reshape(batch)

    def taylor(self, q: ArrayLike) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Value, gradient (d,) and Hessian (d, d) of P at one configuration q (n,), storage order."""
        x = self.reduce(q)
        plan = self.plan
        v = _K.taylor(
            self.coef, self.shape, self.off, self.kind, self.freq, x, *plan[:4], *_K.workspace(self.shape)
        )
        return float(v[0]), v[plan[4]], v[plan[5]]

    def box_bounds(self, lo: ArrayLike, hi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """P at the centres and the certified upper bounds of w^2 on boxes [lo, hi] (B, n) (rad).

        The bound of the branch and bound (margins included): ``w^2 <= upper`` on each box.
        """
        LO = self.reduce(np.atleast_2d(lo))
        HI = self.reduce(np.atleast_2d(hi))
        if LO.shape != HI.shape or np.any(LO > HI):
            raise InputError("box_bounds: lo and hi must have one shape (B, n) with lo <= hi")
        out = _K.bound_boxes(*_kernel_args(self, 1.0), LO, HI, self.gamma * self.S0 + self.eps, self.gamma)
        return out[:, 0].copy(), out[:, 1].copy()

    def bound_error(self, h: NDArray[np.float64]) -> float:
        """Evaluation error of f + g.delta + delta^T H delta / 2 for |delta| <= h (d,) (storage order)."""
        return self.gamma * (self.S0 + float(self.S1 @ h) + 0.5 * float(h @ self.S2 @ h))

    def summary(self) -> dict[str, Any]:
        """A JSON-able description."""
        return {
            "form": "w^2 = det(J J^T) as a real trigonometric polynomial (basis 1, cos m q, sin m q per joint)",
            "active_joints": [j + 1 for j in sorted(self.joints)],
            "degree_bound": list(self.degree_bound),
            "degree": list(self.degree),
            "terms": self.terms,
            "eps_w2": self.eps,
            "grid_error_w2": self.grid_error,
            "verification_residual_w2": self.residual,
            "seconds": self.seconds,
        }


@functools.cache
def _plan(d: int, order: int) -> tuple[NDArray[np.int64], ...]:
    """(start, src, rr, dst) of the contraction plan, then (order 3) the slots of g (d,), H (d, d) and D3."""
    slots, (start, src, rr, dst) = _K.slot_tables(d, order)
    if order < 3:
        return start, src, rr, dst
    index = {a: i for i, a in enumerate(slots)}
    gi = np.array([index[(i,)] for i in range(d)], np.int64)
    hi2 = np.array([[index[tuple(sorted((i, j)))] for j in range(d)] for i in range(d)], np.int64)
    ti = np.empty((d, d, d), np.int64)
    for i, j, k in itertools.product(range(d), repeat=3):
        ti[i, j, k] = index[tuple(sorted((i, j, k)))]
    return start, src, rr, dst, gi, hi2, ti


_POLY_CACHE: weakref.WeakKeyDictionary[Arm, ManipulabilityPolynomial] = weakref.WeakKeyDictionary()


def _w2(arm: Arm, Q: NDArray[np.float64], frame: str) -> NDArray[np.float64]:
    J = arm.jacobian(Q, frame=frame, check_limits=False)  # type: ignore[arg-type]
    return np.linalg.det(J @ np.swapaxes(J, -1, -2))


def _real_transform(N: int, freqs: list[int]) -> tuple[NDArray[np.complex128], list[int], list[int]]:
    """Rows mapping N complex Fourier coefficients (numpy FFT order) to the kept real basis."""
    m = np.rint(np.fft.fftfreq(N, 1.0 / N)).astype(int)
    rows, kinds, fr = [], [], []
    for k in freqs:
        if k == 0:
            r = np.zeros(N, complex)
            r[m == 0] = 1.0
            rows.append(r)
            kinds.append(0)
            fr.append(0)
        else:  # c_k e^{ikq} + c_-k e^{-ikq} = (c_k + c_-k) cos kq + i (c_k - c_-k) sin kq
            r = np.zeros(N, complex)
            r[m == k], r[m == -k] = 1.0, 1.0
            s = np.zeros(N, complex)
            s[m == k], s[m == -k] = 1j, -1j
            rows += [r, s]
            kinds += [1, 2]
            fr += [k, k]
    return np.array(rows), kinds, fr


def manipulability_polynomial(arm: Arm, verify: int = 512, seed: int = 0) -> ManipulabilityPolynomial:
    """Fit w^2 of ``arm`` exactly as a trigonometric polynomial (cached per arm).

    Args:
        arm: any arm (only ``arm.jacobian``, ``arm.manipulability``, limits and ``n`` are used).
        verify: number of random configurations (all joints, within the limits) at which the
            polynomial is compared with ``arm.manipulability``.
        seed: their seed.

    Raises:
        ConfigError: if the fitted polynomial misses w^2 at the verification configurations by more
            than its error bound allows (a chain that is not a revolute serial chain).
    """
    cached = _POLY_CACHE.get(arm)
    if cached is not None:
        return cached
    t0 = time.perf_counter()
    n = arm.n
    D = degree_bounds(n)
    N = [2 * d + 1 for d in D]
    axes = [2.0 * np.pi * np.arange(m) / m for m in N]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    V = _w2(arm, Q, "base")
    V2 = _w2(arm, Q, "tool")
    vmax = float(np.abs(V).max())
    grid_error = max(10.0 * float(np.abs(V - V2).max()), 64.0 * U * vmax)
    active0 = [j for j in range(n) if N[j] > 1]
    c = (np.fft.fftn(V.reshape(N)) / V.size).reshape([N[j] for j in active0])
    K_all = c.size
    # l2 norms of the coefficient errors: the DFT of the grid errors (Parseval: <= e_grid) and the FFT's
    # own rounding (<= 5 log2(K) u |c|_2, |c|_2 <= max |V|); the l1 norm bounds the error of P everywhere
    fft_error = 5.0 * math.log2(K_all) * U * vmax
    coef_error = math.sqrt(K_all) * (grid_error + fft_error)
    ac = np.abs(c)
    total = float(ac.sum())
    keep: list[list[int]] = []
    dropped = 0.0
    for a in range(len(active0)):
        m = np.abs(np.rint(np.fft.fftfreq(c.shape[a], 1.0 / c.shape[a])).astype(int))
        ca = np.moveaxis(ac, a, 0)
        mass = [float(ca[m == k].sum()) for k in range(int(m.max()) + 1)]
        kept = [k for k, w in enumerate(mass) if k == 0 or w > DROP * total]
        keep.append(kept)
    # drop the frequencies not kept (their weight goes into the error bound)
    mask = np.ones(c.shape, bool)
    for a in range(len(active0)):
        m = np.abs(np.rint(np.fft.fftfreq(c.shape[a], 1.0 / c.shape[a])).astype(int))
        ok = np.isin(m, keep[a])
        shape = [1] * c.ndim
        shape[a] = -1
        mask &= ok.reshape(shape)
    dropped = float(ac[~mask].sum())
    ck = np.where(mask, c, 0.0)
    # joints with only frequency 0 left are inactive too
    active_local = [a for a in range(len(active0)) if len(keep[a]) > 1]
    ck = (
        ck.sum(axis=tuple(a for a in range(len(active0)) if a not in active_local))
        if len(active_local) < len(active0)
        else ck
    )
    keep = [keep[a] for a in active_local]
    active = [active0[a] for a in active_local]
    # storage order: the largest basis first (the kernel contracts the first axis first)
    perm = sorted(range(len(active)), key=lambda a: -(2 * len(keep[a]) - 1))
    ck = np.transpose(ck, perm)
    keep = [keep[a] for a in perm]
    joints = tuple(active[a] for a in perm)
    # complex -> real basis, axis by axis
    Cr = ck.astype(complex)
    kinds: list[int] = []
    freqs: list[int] = []
    sizes: list[int] = []
    absfreq = []
    for a in range(len(joints)):
        W, kd, fr = _real_transform(ck.shape[a], keep[a])
        Cr = np.moveaxis(np.tensordot(W, Cr, axes=([1], [a])), 0, a)
        kinds += kd
        freqs += fr
        sizes.append(len(kd))
        absfreq.append(np.abs(np.rint(np.fft.fftfreq(ck.shape[a], 1.0 / ck.shape[a]))))
    coef = np.ascontiguousarray(Cr.real).ravel()
    d = len(joints)
    # derivative bounds from the complex coefficients: |d^3 P / dq_i dq_j dq_k| <= sum |c| |k_i k_j k_l|
    acc = np.abs(ck)
    kg = np.meshgrid(*absfreq, indexing="ij")
    T3 = np.empty((d, d, d))
    for i, j, k in itertools.product(range(d), repeat=3):
        T3[i, j, k] = float((acc * kg[i] * kg[j] * kg[k]).sum())
    T3 *= 1.0 + 1e-12  # the sums' own rounding (positive terms)
    T4 = np.empty((d, d, d, d))
    for i, j, k, m in itertools.product(range(d), repeat=4):
        T4[i, j, k, m] = float((acc * kg[i] * kg[j] * kg[k] * kg[m]).sum())
    T4 *= 1.0 + 1e-12
    # evaluation-error scales from the real coefficients
    rabs = np.abs(Cr.real)
    mg = np.meshgrid(*[np.array(fr, float) for fr in _split(freqs, sizes)], indexing="ij")
    S0 = float(rabs.sum())
    S1 = np.array([float((rabs * mg[i]).sum()) for i in range(d)])
    S2 = np.array([[float((rabs * mg[i] * mg[j]).sum()) for j in range(d)] for i in range(d)])
    S3 = np.empty((d, d, d))
    for i, j, k in itertools.product(range(d), repeat=3):
        S3[i, j, k] = float((rabs * mg[i] * mg[j] * mg[k]).sum())
    qmax = float(max(np.abs(arm.lower).max(), np.abs(arm.upper).max()))
    gamma = 2.0 * U * sum(sz + 3 + max(_split(freqs, sizes)[a]) * qmax for a, sz in enumerate(sizes))
    eps = (coef_error + dropped + 1e-300) * 2.0  # x 2: the real transform's rounding, with room
    degree = [0] * n
    for a, j in enumerate(joints):
        degree[j] = max(keep[a])
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    poly = ManipulabilityPolynomial(
        joints=joints,
        shape=np.array(sizes, dtype=np.int64),
        coef=coef,
        off=off,
        kind=np.array(kinds, dtype=np.int64),
        freq=np.array(freqs, dtype=np.float64),
        T3=T3,
        T4=T4,
        S0=S0,
        S1=S1,
        S2=S2,
        S3=S3,
        gamma=gamma,
        eps=eps,
        degree_bound=D,
        degree=tuple(degree),
        n=n,
        residual=0.0,
        grid_error=grid_error,
        seconds=0.0,
    )
    rng = np.random.default_rng(seed)
    Qv = rng.uniform(arm.lower, arm.upper, size=(verify, n))
    res = float(np.abs(poly(Qv) - np.asarray(arm.manipulability(Qv)) ** 2).max())
    if res > 100.0 * (eps + gamma * S0) + 1e-12 * vmax:
        raise ConfigError(
            f"the trigonometric model of w^2 misses arm {arm.name!r} by {res:.3g} at random configurations "
            f"(bound {eps:.3g}): is it a serial chain of revolute joints?"
        )
    object.__setattr__(poly, "residual", res)
    object.__setattr__(poly, "seconds", time.perf_counter() - t0)
    _POLY_CACHE[arm] = poly
    return poly


def _split(values: Sequence[int], sizes: Sequence[int]) -> list[list[int]]:
    out, i = [], 0
    for s in sizes:
        out.append(list(values[i : i + s]))
        i += s
    return out


# --------------------------------------------------------------------------- symmetry reduction
_SYM_TOL = 1e-13  # an invariance is used when sum |C(T) - C| <= this share of sum |C|


def _joint_signs(poly: ManipulabilityPolynomial, a: int) -> list[NDArray[np.float64]]:
    """Sign of each basis function of storage axis a under q -> q, q + pi, -q, pi - q."""
    k = poly.kind[poly.off[a] : poly.off[a] + poly.shape[a]]
    m = poly.freq[poly.off[a] : poly.off[a] + poly.shape[a]]
    par = np.where(np.rint(m).astype(np.int64) % 2 == 0, 1.0, -1.0)
    return [np.ones_like(m), par, np.where(k == 2, -1.0, 1.0), np.where(k == 2, -par, par)]


def _reduce_box(
    poly: ManipulabilityPolynomial,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    centre: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, list[str]]:
    """A smaller box with the same maximum (and minimum) of P, up to the returned margin (w^2 units).

    Two exact reductions, both rigorous for the model P (and so, with ``eps``, for w^2):

    * *Period.* P is a trigonometric polynomial with integer frequencies; if the frequencies kept in
      joint a have greatest common divisor g, P is ``2 pi / g``-periodic in q_a, so a joint range wider
      than the period is cut to ``[lo, lo + 2 pi / g]`` (inside the limits: every value of the range is
      attained there). xArm7's +-2 pi joints lose 3/4 of their range.
    * *Symmetry.* A map T acting on each active joint by one of q, q + pi, -q, pi - q multiplies
      each real coefficient by a sign (q + pi: (-1)^m; -q: -1 on sines; pi - q: (-1)^m on cosines,
      -(-1)^m on sines). All 4^d maps are tried on the coefficients; if ``delta = sum |C(T) - C|`` is at
      most 1e-13 of ``sum |C|`` then ``|P(T q) - P(q)| <= delta`` everywhere. If T maps the box into
      itself (modulo the period) and reflects joint b (about 0, with limits [-a, a]; or on a joint
      whose range is a whole period, about 0 or pi / 2, or shifts it by pi with period 2 pi), every q
      of the box with q_b in the other half has its image T q in the half kept, so the maximum over the
      box is at most the maximum over the half plus delta (added to the upper bound). Joints already
      halved must be left alone by the later maps. Baxter, Panda and iiwa14 have such maps (products of
      reflections of pairs of joints and shifts by pi, the arms' zero offsets and +-90 degree twists);
      the offset chains of xArm7 and Sawyer show none.

    Floating point: a kept window or half is widened outward by ``1e-14 (1 + |endpoint|)`` beyond the
    float period / centre (the float 2 pi is below the true one), so that it always holds a whole true
    period or half period. ``centre`` (storage order, optional) starts a window at a copy of
    ``centre - period / 4`` instead of at ``lo`` (no fewer boxes on xArm7: a maximum at a window's end
    is met twice, half each time).

    Returns:
        (lo, hi, delta, notes): the reduced box (storage order), the margin to add to upper bounds, and
        one line per reduction for the certificate.
    """
    lo, hi = lo.copy(), hi.copy()
    olo, ohi = lo.copy(), hi.copy()  # the box itself: a restricted half must lie inside it
    d = lo.size
    notes: list[str] = []
    per = np.empty(d)
    for a in range(d):
        fr = np.rint(poly.freq[poly.off[a] : poly.off[a] + poly.shape[a]]).astype(np.int64)
        g = int(np.gcd.reduce(fr[fr > 0])) if np.any(fr > 0) else 1
        per[a] = 2.0 * np.pi / g
        if hi[a] - lo[a] >= per[a]:
            st = lo[a]
            if centre is not None:
                st = float(centre[a]) - 0.25 * per[a]  # a copy of it (period per) in [lo, hi - per]
                st += math.ceil((lo[a] - st) / per[a]) * per[a]
                st = min(max(st, lo[a]), hi[a] - per[a])
            st = max(lo[a], st - 1e-14 * (1.0 + abs(st)))
            new = min(hi[a], st + per[a] + 1e-14 * (1.0 + abs(st) + per[a]))
            if new < hi[a] or st > lo[a]:
                notes.append(
                    f"joint {poly.joints[a] + 1}: period 2 pi / {g}, range cut to [{st:.6g}, {new:.6g}]"
                )
            lo[a], hi[a] = st, new
    full = [hi[a] - lo[a] >= per[a] * (1.0 - 1e-15) for a in range(d)]
    C = poly.coef.reshape(poly.shape)
    S0 = float(np.abs(C).sum())
    signs = [_joint_signs(poly, a) for a in range(d)]
    delta = 0.0
    done: set[int] = set()
    for T in itertools.product(range(4), repeat=d):
        if not any(T) or any(T[a] for a in done):
            continue
        # T must map the box into itself: a whole period, or a reflection about 0 of a symmetric range
        if not all(t == 0 or full[a] or (t == 2 and lo[a] == -hi[a]) for a, t in enumerate(T)):
            continue
        cand = None
        for a, t in enumerate(T):
            if t == 2 and not full[a] and lo[a] == -hi[a] and hi[a] > 0:
                cand = (a, 0.0, hi[a])
            elif full[a] and t in (1, 2, 3):
                if t == 1:
                    if per[a] < 2.0 * np.pi * (1 - 1e-15):
                        continue  # a shift by pi is the identity of a period-pi joint
                    s = lo[a]
                else:
                    s = 0.0 if t == 2 else 0.5 * np.pi
                half = 0.5 * per[a]
                pad = 1e-14 * (1.0 + abs(s) + 2.0 * per[a] + float(np.abs(olo[a])))
                if t != 1:  # any copy of the half (period per) inside the limits will do
                    s += math.ceil((olo[a] + pad - s) / per[a]) * per[a]
                if olo[a] <= s - pad and s + half + pad <= ohi[a]:
                    cand = (a, s - pad, s + half + pad)
                elif t == 1 and s == lo[a] and s + half + pad <= hi[a]:
                    cand = (a, s, s + half + pad)  # the window's own start: exact
            if cand is not None:
                break
        if cand is None:
            continue
        S = signs[0][T[0]]
        for a in range(1, d):
            S = np.multiply.outer(S, signs[a][T[a]])
        dl = float(np.abs(C * S - C).sum())
        if dl > _SYM_TOL * S0:
            continue
        a, s, e = cand
        lo[a], hi[a] = s, e
        full[a] = False
        done.add(a)
        delta += dl * (1.0 + 1e-12)
        names = ("q", "q + pi", "-q", "pi - q")
        notes.append(
            f"symmetry P(T q) = P(q) (+- {dl:.2g}), T = ("
            + ", ".join(f"q{poly.joints[i] + 1} -> {names[t].replace('q', f'q{poly.joints[i] + 1}')}"
                        for i, t in enumerate(T) if t)
            + f"): joint {poly.joints[a] + 1} restricted to [{s:.6g}, {e:.6g}]"
        )  # fmt: skip
    return lo, hi, delta, notes


# --------------------------------------------------------------------------- results
@dataclass
class Certificate:
    """How a certified extreme was obtained.

    Attributes:
        bound: the bound used, in words.
        boxes: boxes split (each into two), pruned: boxes dropped by their bound, remaining: boxes left
            in the queue at the end (all with a bound within the tolerance), depth: the most splits
            of one box.
        evaluations: bound evaluations (value, gradient and Hessian of P at a box centre).
        seconds: wall time (the polynomial's fit included), threads: numba threads.
        rounding: the margins added (w^2 units) and why they suffice.
        polynomial: the polynomial's summary.
    """

    bound: str
    boxes: int
    pruned: int
    remaining: int
    depth: int
    evaluations: int
    seconds: float
    threads: int
    rounding: dict[str, Any]
    polynomial: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "bound": self.bound,
            "boxes_split": self.boxes,
            "boxes_pruned": self.pruned,
            "boxes_remaining": self.remaining,
            "max_depth": self.depth,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "threads": self.threads,
            "rounding": self.rounding,
            "polynomial": self.polynomial,
        }


@dataclass
class SingularityCertificate:
    """A verified singular configuration: J(q)^T u = 0, |u| = 1 has exactly one root in the box.

    Attributes:
        q: the float configuration (n,) (rad) at the centre of the verified box.
        joints: the two joints (0-based) solved for; the others are held at q.
        q_box: their verified intervals, (2, 2) rows [lo, hi] (rad).
        u: the unit vector (6,) with J^T u ~ 0 (its rows [v; omega] of the dual wrench).
        radius: the verified box's radius (the same in the two joints and in u).
        contraction: ``max |K(X) - x| / radius(X)`` (< 1: the Krawczyk test passed).
        method: in words.
    """

    q: NDArray[np.float64]
    joints: tuple[int, int]
    q_box: NDArray[np.float64]
    u: NDArray[np.float64]
    radius: float
    contraction: float
    method: str

    def to_json(self) -> dict[str, Any]:
        return {
            "q": [float(x) for x in self.q],
            "joints_solved": [j + 1 for j in self.joints],
            "q_box": self.q_box.tolist(),
            "u": [float(x) for x in self.u],
            "radius": self.radius,
            "contraction": self.contraction,
            "method": self.method,
        }


@dataclass
class CertifiedExtreme:
    """A certified maximum or minimum of w over a box.

    Attributes:
        kind: ``"max"`` or ``"min"``.
        lower, upper: the true extreme of w lies in [lower, upper].
        q: a configuration (n,) (rad) where w >= lower (max) or w <= upper (min).
        w: w at q by ``arm.manipulability``.
        box: the joint box searched, (2, n) rows [lower, upper] (rad).
        certificate: the branch-and-bound certificate.
        singularity: for a minimum of 0, the verified singular configuration.
    """

    kind: str
    lower: float
    upper: float
    q: NDArray[np.float64]
    w: float
    box: NDArray[np.float64]
    certificate: Certificate
    singularity: SingularityCertificate | None = None

    @property
    def rel_width(self) -> float:
        """(upper - lower) / upper (0 for an exact 0 minimum)."""
        return (self.upper - self.lower) / self.upper if self.upper > 0 else 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "lower": self.lower,
            "upper": self.upper,
            "rel_width": self.rel_width,
            "q": [float(x) for x in self.q],
            "w": self.w,
            "box": self.box.tolist(),
            "certificate": self.certificate.to_json(),
            "singularity": self.singularity.to_json() if self.singularity else None,
        }


@dataclass
class CertifiedJointMap:
    """Certified best and worst w with one joint fixed at each of several values.

    Attributes:
        joint: the fixed joint (0-based); values: its values (m,) (rad).
        best_lower, best_upper: bounds of the best w at each value, (m,).
        worst_lower, worst_upper: bounds of the worst w, (m,) (0, 0 where a singularity is verified).
        best, worst: the full results.
    """

    joint: int
    values: NDArray[np.float64]
    best_lower: NDArray[np.float64]
    best_upper: NDArray[np.float64]
    worst_lower: NDArray[np.float64]
    worst_upper: NDArray[np.float64]
    best: list[CertifiedExtreme] = field(repr=False)
    worst: list[CertifiedExtreme] = field(repr=False)


# --------------------------------------------------------------------------- branch and bound
@contextlib.contextmanager
def _threads(workers: int | None) -> Iterator[int]:
    """numba's thread count for the block (all cores by default)."""
    old = numba.get_num_threads()
    if workers is None:
        yield old
        return
    if not 1 <= workers <= numba.config.NUMBA_NUM_THREADS:
        raise InputError(f"workers must be between 1 and {numba.config.NUMBA_NUM_THREADS}, got {workers}")
    numba.set_num_threads(workers)
    try:
        yield workers
    finally:
        numba.set_num_threads(old)


def _check_box(arm: Arm, box: ArrayLike | None) -> NDArray[np.float64]:
    """The box (2, n) [lower; upper] (rad): the joint limits, or a validated user box inside them."""
    lim = np.array([arm.lower, arm.upper], dtype=np.float64)
    if box is None:
        return lim
    try:
        B = np.array(box, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"box must be numbers of shape (2, {arm.n}), got {box!r}") from exc
    if B.shape != (2, arm.n) or not np.isfinite(B).all():
        raise InputError(
            f"box must be finite numbers of shape (2, {arm.n}) rows [lower, upper], got {B.shape}"
        )
    for j in range(arm.n):
        name = arm.joint_names[j]
        if B[0, j] > B[1, j]:
            raise InputError(f"box: joint {name} lower {B[0, j]:.6g} exceeds upper {B[1, j]:.6g}")
        if B[0, j] < lim[0, j] or B[1, j] > lim[1, j]:
            raise InputError(
                f"box: joint {name} [{B[0, j]:.6g}, {B[1, j]:.6g}] rad leaves its limits "
                f"[{lim[0, j]:.6g}, {lim[1, j]:.6g}]"
            )
    return B


def _check_budget(abs_tol: float, max_boxes: int) -> None:
    """abs_tol a finite number >= 0 (a negative one squared was a loose tolerance: abs_tol = -1 certified
    Baxter's max to 1.4 % instead of 1e-6) and max_boxes an integer >= 1."""
    if not (isinstance(abs_tol, int | float) and math.isfinite(abs_tol) and abs_tol >= 0):
        raise InputError(f"abs_tol must be a finite number >= 0, got {abs_tol!r}")
    if isinstance(max_boxes, bool) or not isinstance(max_boxes, int | np.integer) or max_boxes < 1:
        raise InputError(f"max_boxes must be an integer >= 1, got {max_boxes!r}")


def _kernel_args(poly: ManipulabilityPolynomial, sign: float) -> tuple[Any, ...]:
    S = (poly.S1, poly.S2, poly.S3)
    return (sign * poly.coef, poly.shape, poly.off, poly.kind, poly.freq, poly.plan, poly.T3, poly.T4, S)


def _local_best(
    poly: ManipulabilityPolynomial,
    lo: NDArray,
    hi: NDArray,
    sign: float,
    n_starts: int = 12,
    grid: _ValueGrid | None = None,
) -> tuple[NDArray[np.float64], float]:
    """A good point of sign * P on [lo, hi] (storage order): coarse grid, then L-BFGS-B.

    With ``grid`` (a value grid of sign * P over the box), the starts are its best points, at most
    ``n_starts // 2`` of them, each at least a tenth of the box's width from the others.
    """
    from scipy.optimize import minimize

    d = lo.size
    args = (sign * poly.coef, poly.shape, poly.off, poly.kind, poly.freq)
    if grid is None:
        per = max(2, round(6000 ** (1.0 / d)))
        axes = [np.linspace(lo[i], hi[i], per) if hi[i] > lo[i] else np.array([lo[i]]) for i in range(d)]
        G = np.ascontiguousarray(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d))
        vals = _K.values(*args, *_plan(d, 0), G)
        order = np.argsort(-vals)[: max(1, n_starts)]
    else:
        top = np.argpartition(-grid.G, min(4096, grid.G.size - 1))[:4096]
        top = top[np.argsort(-grid.G[top])]
        idx = np.unravel_index(top, tuple(int(n) for n in grid.shape))
        G = np.stack([grid.X[a, idx[a]] for a in range(d)], axis=1)
        vals = grid.G[top]
        sep = 0.1 * (hi - lo)
        chosen: list[int] = []
        for i in range(len(top)):
            if all(np.any(np.abs(G[i] - G[j]) > sep) for j in chosen):
                chosen.append(i)
                if len(chosen) >= max(1, n_starts // 2):
                    break
        order = np.array(chosen)
    p1 = _plan(d, 1)
    wa, wb = _K.workspace(poly.shape, 1)
    bounds = list(zip(lo, hi, strict=True))

    def f(x: NDArray) -> tuple[float, NDArray]:
        v = _K.taylor(*args, np.clip(x, lo, hi), *p1, wa, wb)
        return -float(v[0]), -v[1 : 1 + d]

    best_x = np.ascontiguousarray(G[order[0]], dtype=np.float64)
    best_v = float(_K.taylor(*args, best_x, *p1, wa, wb)[0])  # the kernel's value: its error bound applies
    for i in order:
        r = minimize(
            f, G[i], jac=True, method="L-BFGS-B", bounds=bounds, options={"ftol": 1e-15, "gtol": 1e-13}
        )
        x = np.clip(r.x, lo, hi)
        v = float(_K.taylor(*args, x, *p1, wa, wb)[0])
        if v > best_v:
            best_x, best_v = x, v
    return best_x, best_v


GRID_POINTS = 1 << 25  # values of P stored for the grid bound (268 MB)
GRID_FLOOR = 1e-4  # ... at most as many as a curvature term of this share of sum |coef| needs


@dataclass(frozen=True, eq=False)
class _ValueGrid:
    """sign * P on a tensor grid over a box, for the grid bound of :func:`_K.bound_boxes_grid`.

    Attributes:
        G: the values, flat in C order over ``shape`` (float64).
        shape: points per axis (d,).
        X: the coordinates per axis (d, max(shape)) (rad); the first and last of each axis are the
            box's ends exactly.
        add: what the kernel adds to the largest vertex value (w^2 units): the curvature term
            ``sum_a M2_a dx_a^2 / 8``, ``eps`` and the values' rounding error.
        M2: ``sum |coef| m_a^2`` >= |d^2 P / dq_a^2| everywhere (d,).
        seconds: time to build it.
    """

    G: NDArray[np.float64]
    shape: NDArray[np.int64]
    X: NDArray[np.float64]
    add: float
    M2: NDArray[np.float64]
    seconds: float


def _value_grid(
    poly: ManipulabilityPolynomial, lo: NDArray, hi: NDArray, sign: float, points: int = GRID_POINTS
) -> _ValueGrid:
    """sign * P on a grid over [lo, hi] (storage order) with about ``points`` points.

    **The grid bound.** On a grid cell (widths dx_a), the multilinear interpolant I of P's vertex
    values is at most their largest value, and ``P - I = sum_a I_1 .. I_{a-1} (P - I_a P)``
    (I_a: linear interpolation along axis a, a convex combination), with ``|P - I_a P| <=
    M2_a dx_a^2 / 8`` on the cell (the 1-D linear interpolation error), M2_a >= |d^2 P / dq_a^2|. So
    on a box, P <= the largest value at the vertices of the cells that meet it + sum_a M2_a dx_a^2 / 8.
    Points per axis are proportional to ``range_a sqrt(M2_a)`` (which balances the curvature terms).
    The values come from a tensor contraction of the coefficients with the basis at the grid
    coordinates: each errs by at most ``2 u sum_a (N_a + 3 + m_a max|x_a|) sum |coef|`` (the bound of
    the module docstring with the grid's coordinates), added with ``eps`` to the bound.
    """
    t0 = time.perf_counter()
    d = lo.size
    Cr = poly.coef.reshape(poly.shape)
    fr = _split(list(poly.freq), list(poly.shape))
    kd = _split(list(poly.kind), list(poly.shape))
    M2 = np.array([float((np.abs(Cr) * _axis_weight(fr, a, 2)).sum()) for a in range(d)]) * (1.0 + 1e-10)
    rng = hi - lo
    act = rng > 0
    w = np.where(act, rng * np.sqrt(np.maximum(M2, 1e-300)), 1.0)
    na = int(act.sum())
    sc = (points / float(np.prod(w[act]))) ** (1.0 / max(na, 1)) if na else 0.0
    # no finer than a curvature term of GRID_FLOOR sum|coef| (a small box: the Taylor bound is better there)
    need = np.ceil(rng * np.sqrt(M2 * na * 8.0 / (GRID_FLOOR * poly.S0))) + 1
    shape = np.where(act, np.clip(np.minimum(np.rint(sc * w), need), 2, 4096), 1).astype(np.int64)
    X = np.zeros((d, int(shape.max())))
    # contract the last axis by one matrix product, its grid axis becoming the first: after d steps
    # the axes are back in order, with no transposed copies
    vals = (Cr * sign).reshape(-1, int(poly.shape[-1]))
    gam = 0.0
    add = 0.0
    for a in range(d - 1, -1, -1):
        n = int(shape[a])
        x = np.linspace(lo[a], hi[a], n) if n > 1 else np.array([lo[a]])
        x[0] = lo[a]
        x[-1] = hi[a]
        X[a, :n] = x
        m = np.array(fr[a])
        k = np.array(kd[a])
        Bm = np.where(k == 0, 1.0, np.where(k == 1, np.cos(np.outer(x, m)), np.sin(np.outer(x, m))))
        vals = Bm @ vals.T  # (n_a, rest)
        if a > 0:
            vals = vals.reshape(-1, int(poly.shape[a - 1]))
        gam += poly.shape[a] + 3 + float(m.max()) * float(np.abs(x).max())
        if n > 1:
            dx = float(np.diff(x).max()) * (1.0 + 1e-12)
            add += M2[a] * dx * dx / 8.0
    gam *= 2.0 * U
    add = (add + poly.eps + gam * poly.S0) * (1.0 + 1e-12) + 1e-15 * poly.S0
    G = np.ascontiguousarray(vals).ravel()
    return _ValueGrid(G, shape, X, add, M2, time.perf_counter() - t0)


def _axis_weight(fr: list[list[float]], a: int, p: int) -> NDArray[np.float64]:
    """|m_a|^p broadcast over the coefficient tensor."""
    shape = [1] * len(fr)
    shape[a] = len(fr[a])
    return (np.abs(np.array(fr[a], dtype=np.float64)) ** p).reshape(shape)


@dataclass
class _BBResult:
    lower: float  # of max sign*P (w^2 units, margins applied)
    upper: float
    x: NDArray[np.float64]
    boxes: int
    pruned: int
    remaining: int
    depth: int
    evaluations: int
    converged: bool


def _branch_and_bound(
    poly: ManipulabilityPolynomial,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    sign: float,
    rel_tol: float,
    max_boxes: int,
    abs_tol: float = 0.0,
    L0: float = -math.inf,
    grid_points: int = GRID_POINTS,
) -> _BBResult:
    """Maximise sign * P over [lo, hi] (storage order) to ``sqrt(U) <= (1 + rel_tol) sqrt(L)``.

    ``L0``: a proved lower bound of the maximum known from elsewhere (another piece of a larger box):
    it prunes and ends the search here too, while ``lower`` and ``x`` stay this box's own.
    """
    args = _kernel_args(poly, sign)
    e0 = poly.gamma * poly.S0 + poly.eps
    grid = _value_grid(poly, lo, hi, sign, grid_points)
    x0, v0 = _local_best(poly, lo, hi, sign, grid=grid)
    margin = poly.gamma * poly.S0 + poly.eps  # the computed centre value errs by gamma S0; P vs w^2 by eps
    L = v0 - margin
    best_x = x0
    gargs = (grid.G, grid.shape, grid.X, grid.add, grid.M2)

    def bound(LO: NDArray, HI: NDArray, L: float) -> NDArray:
        return _K.bound_boxes_grid(*args, LO, HI, e0, poly.gamma, *gargs, L)

    out = bound(lo[None], hi[None], -math.inf)
    if out[0, 0] - margin > L:
        L, best_x = float(out[0, 0] - margin), 0.5 * (lo + hi)
    heap: list[tuple[float, int]] = [(-float(out[0, 1]), 0)]
    store: dict[int, tuple[NDArray, NDArray, int, int]] = {0: (lo.copy(), hi.copy(), int(out[0, 2]), 0)}
    nid = 1
    boxes = pruned = 0
    depth = 0
    evaluations = 1

    def target(L: float) -> float:
        if sign > 0:  # maximum of P = w^2 >= 0: relative on w
            return max(L * (1.0 + rel_tol) ** 2, L + abs_tol)
        return L + max(abs(L) * 2.0 * rel_tol, abs_tol)  # maximum of -P: relative on P

    converged = True
    Lown = L
    L = max(L, L0)
    while heap and -heap[0][0] > target(L):
        if boxes >= max_boxes:
            converged = False
            break
        thr = target(L)
        batch = []
        while heap and len(batch) < BATCH and -heap[0][0] > thr:
            batch.append(store.pop(heapq.heappop(heap)[1]))
        LO = np.empty((2 * len(batch), lo.size))
        HI = np.empty_like(LO)
        deps = []
        for r, (bl, bh, ax, dep) in enumerate(batch):
            mid = 0.5 * (bl[ax] + bh[ax])
            LO[2 * r] = bl
            HI[2 * r] = bh
            HI[2 * r, ax] = mid
            LO[2 * r + 1] = bl
            LO[2 * r + 1, ax] = mid
            HI[2 * r + 1] = bh
            deps += [dep + 1, dep + 1]
        out = bound(LO, HI, L)
        boxes += len(batch)
        evaluations += len(LO)
        i = int(np.argmax(out[:, 0]))
        if out[i, 0] - margin > Lown:
            Lown = float(out[i, 0] - margin)
            best_x = 0.5 * (LO[i] + HI[i])
            L = max(L, Lown)
        for r in range(len(LO)):
            if out[r, 1] >= L:
                store[nid] = (LO[r], HI[r], int(out[r, 2]), deps[r])
                heapq.heappush(heap, (-float(out[r, 1]), nid))
                nid += 1
                depth = max(depth, deps[r])
            else:
                pruned += 1
    upper = max(-heap[0][0], Lown) if heap else Lown
    return _BBResult(Lown, upper, best_x, boxes, pruned, len(heap), depth, evaluations, converged)


def _cut(lo: NDArray[np.float64], hi: NDArray[np.float64], pieces: int) -> list[tuple[NDArray, NDArray]]:
    """[lo, hi] cut into ``pieces`` boxes (the widest axis halved, repeatedly; float midpoints shared)."""
    out = [(lo.copy(), hi.copy())]
    while len(out) < pieces:
        out.sort(key=lambda b: -float((b[1] - b[0]).max()))
        bl, bh = out.pop(0)
        ax = int(np.argmax(bh - bl))
        mid = 0.5 * (bl[ax] + bh[ax])
        h1, l2 = bh.copy(), bl.copy()
        h1[ax], l2[ax] = mid, mid
        out += [(bl, h1), (l2, bh)]
    return out


def _piece(
    poly: ManipulabilityPolynomial,
    lo: NDArray,
    hi: NDArray,
    rel_tol: float,
    max_boxes: int,
    abs_tol: float,
    L0: float,
    threads: int | None,
    grid_points: int = GRID_POINTS,
) -> _BBResult:
    """One Dask task: the branch and bound of one piece (on ``threads`` numba threads; None: all)."""
    with _threads(threads):
        return _branch_and_bound(poly, lo, hi, 1.0, rel_tol, max_boxes, abs_tol, L0, grid_points)


def _dask_branch_and_bound(
    poly: ManipulabilityPolynomial,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    rel_tol: float,
    max_boxes: int,
    abs_tol: float,
    scheduler: str | None,
    dask_workers: int | None,
    pieces: int,
) -> _BBResult:
    from baxter_redundancy.analysis.search import _dask_client

    if not 1 <= pieces <= 4096:
        raise InputError(f"pieces must be between 1 and 4096, got {pieces}")
    x0, v0 = _local_best(poly, lo, hi, 1.0)
    L0 = v0 - (poly.gamma * poly.S0 + poly.eps)
    boxes = _cut(lo, hi, pieces)
    client, cluster, _backend = _dask_client(scheduler, dask_workers)
    try:
        pf = client.scatter(poly, broadcast=True)
        # local worker processes share this machine's cores: one numba thread each
        threads = 1 if scheduler is None else None
        futures = [
            client.submit(
                _piece,
                pf,
                bl,
                bh,
                rel_tol,
                max_boxes,
                abs_tol,
                L0,
                threads,
                max(1 << 20, GRID_POINTS // pieces),
                pure=False,
            )
            for bl, bh in boxes
        ]
        results = client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    best = max(results, key=lambda r: r.lower)
    lower, x = (best.lower, best.x) if best.lower >= L0 else (L0, x0)
    return _BBResult(
        lower,
        max(lower, max(r.upper for r in results)),
        x,
        sum(r.boxes for r in results),
        sum(r.pruned for r in results),
        sum(r.remaining for r in results),
        max(r.depth for r in results),
        sum(r.evaluations for r in results),
        all(r.converged for r in results),
    )


def _full_q(
    poly: ManipulabilityPolynomial, x: NDArray[np.float64], B: NDArray[np.float64]
) -> NDArray[np.float64]:
    """A full configuration (n,): the active joints from x, the others at 0 clipped into the box."""
    q = np.clip(np.zeros(poly.n), B[0], B[1])
    q[list(poly.joints)] = x
    return q


def _rounding(poly: ManipulabilityPolynomial) -> dict[str, Any]:
    return {
        "eps_polynomial_w2": poly.eps,
        "evaluation_w2": poly.gamma * poly.S0,
        "gamma": poly.gamma,
        "relative_enlargement": 1e-12,
        "why": (
            "upper bounds are enlarged and lower bounds reduced by eps (|P - w^2| <= eps everywhere: "
            "sqrt(K) x the grid error (Parseval) + FFT rounding + dropped weight) and by the evaluation "
            "error gamma * sum|c| (1, m, m^2) h, each term a worst case of float64 rounding "
            "(u = 2^-53) of the nested contraction; the grid error is 10 x the largest difference of two "
            "independent float evaluations of w^2"
        ),
    }


BOUND_TEXT = (
    "the smaller of a grid bound (the largest value of P on a 2^25-point tensor grid at the vertices of the "
    "cells meeting the box + sum M2_a dx_a^2 / 8, M2_a = sum |c| m_a^2) and "
    "Taylor at the box centre (value, gradient, Hessian, third derivatives exact from the Fourier "
    "coefficients) with the smaller of the third-order remainder sum T_ijk h_i h_j h_k / 6 and "
    "sum |D3_ijk| h_i h_j h_k / 6 + the fourth-order remainder sum T_ijkl h^4 / 24 (T = sum |c_k| |k_i k_j ...|); "
    "the quadratic bounded per axis + |H_ij| h_i h_j, by g^T (sI - H)^-1 g / 2 + s|h|^2/2, or by the tangent plane "
    "of the concave g.d + d^T (H - sI) d / 2 at its maximiser over the box + s|h|^2/2, whichever is smallest"
)


def _bound_text(notes: list[str]) -> str:
    """BOUND_TEXT and the box reductions of :func:`_reduce_box` (their margin is in the upper bound)."""
    return BOUND_TEXT + ("; box reduced first: " + "; ".join(notes) if notes else "")


def certify_max(
    arm: Arm,
    rel_tol: float = 1e-6,
    box: ArrayLike | None = None,
    workers: int | None = None,
    max_boxes: int = DEFAULT_MAX_BOXES,
    abs_tol: float = 1e-12,
    scheduler: str | None = None,
    dask_workers: int | None = None,
    pieces: int = 16,
) -> CertifiedExtreme:
    """The certified maximum of w over the joint limits (or ``box``), to ``rel_tol`` relative.

    Args:
        arm: any arm.
        rel_tol: stop when ``upper <= (1 + rel_tol) lower``, > 0.
        abs_tol: or when ``upper^2 - lower^2 <= abs_tol^2`` (a box where w is 0 or nearly so).
        box: (2, n) rows [lower, upper] (rad) inside the joint limits; None: the limits.
        workers: numba threads (None: all cores).
        max_boxes: refuse to split more boxes than this (memory; per piece on Dask).
        scheduler, dask_workers: run on Dask, as :func:`.search.run_search` does (an existing
            scheduler's address, or a local cluster of that many worker processes): the box is cut
            into ``pieces``, each searched on a worker with the lower bound of a local optimisation
            over the whole box (so that pieces below it are dropped at once); the answer is the
            largest lower and upper bound over the pieces.

    Returns:
        :class:`CertifiedExtreme` with ``lower <= max w <= upper`` and ``w(q) >= lower``.

    Raises:
        InputError: a bad ``rel_tol``, ``abs_tol``, ``max_boxes``, ``box`` or ``workers``.
        ConfigError: the bound did not reach ``rel_tol`` within ``max_boxes``.
    """
    if not (math.isfinite(rel_tol) and rel_tol > 0):
        raise InputError(f"rel_tol must be a positive number, got {rel_tol!r}")
    _check_budget(abs_tol, max_boxes)
    t0 = time.perf_counter()
    B = _check_box(arm, box)
    with _threads(workers) as threads:
        poly = manipulability_polynomial(arm)
        idx = list(poly.joints)
        lo, hi = B[0, idx].copy(), B[1, idx].copy()
        lo, hi, delta, notes = _reduce_box(poly, lo, hi)
        if scheduler is None and dask_workers is None:
            r = _branch_and_bound(poly, lo, hi, 1.0, rel_tol, max_boxes, abs_tol**2)
        else:
            r = _dask_branch_and_bound(
                poly, lo, hi, rel_tol, max_boxes, abs_tol**2, scheduler, dask_workers, pieces
            )
        r.upper += delta
    if not r.converged:
        raise ConfigError(
            f"certify_max: the bound did not reach rel_tol {rel_tol:g} within {max_boxes:,} boxes "
            f"(interval [{math.sqrt(max(r.lower, 0)):.8g}, {math.sqrt(r.upper):.8g}]); raise max_boxes or rel_tol"
        )
    q = _full_q(poly, r.x, B)
    cert = Certificate(
        _bound_text(notes), r.boxes, r.pruned, r.remaining, r.depth, r.evaluations, time.perf_counter() - t0, threads,
        _rounding(poly), poly.summary(),
    )  # fmt: skip
    return CertifiedExtreme(
        "max", math.sqrt(max(r.lower, 0.0)), math.sqrt(r.upper), q, float(arm.manipulability(q)), B, cert
    )


# --------------------------------------------------------------------------- the minimum
def certify_min(
    arm: Arm,
    box: ArrayLike | None = None,
    rel_tol: float = 1e-6,
    workers: int | None = None,
    max_boxes: int = 200_000,
    abs_tol: float = 1e-9,
) -> CertifiedExtreme:
    """The certified minimum of w over the joint limits (or ``box``).

    A local minimisation of w^2 first looks for a singularity: where w falls below 1e-3 of the
    polynomial's scale, a singular configuration is verified (:func:`verify_singularity`) and the
    minimum is exactly 0. Otherwise the branch and bound certifies the minimum to ``rel_tol``
    relative, or to ``abs_tol`` absolute in w (near a singularity that lies just outside the box,
    or one the verification could not verify: then ``lower`` may be 0).

    Raises:
        InputError: bad arguments. ConfigError: neither a verified singularity nor convergence
        within ``max_boxes``.
    """
    if not (math.isfinite(rel_tol) and rel_tol > 0):
        raise InputError(f"rel_tol must be a positive number, got {rel_tol!r}")
    _check_budget(abs_tol, max_boxes)
    t0 = time.perf_counter()
    B = _check_box(arm, box)
    with _threads(workers) as threads:
        poly = manipulability_polynomial(arm)
        idx = list(poly.joints)
        lo, hi = B[0, idx].copy(), B[1, idx].copy()
        lo, hi, delta, notes = _reduce_box(poly, lo, hi)
        x, v = _local_best(poly, lo, hi, -1.0)
        if -v < 1e-6 * poly.S0:
            q = _full_q(poly, x, B)
            sing = None
            with contextlib.suppress(ConfigError):
                sing = verify_singularity(arm, q, box=B)
            if sing is not None:
                cert = Certificate(
                    "a verified singular configuration (Krawczyk, interval arithmetic) lies in the box",
                    0, 0, 0, 0, 0, time.perf_counter() - t0, threads, _rounding(poly), poly.summary(),
                )  # fmt: skip
                qs = sing.q
                return CertifiedExtreme(
                    "min", 0.0, 0.0, qs, float(arm.manipulability(qs, check_limits=False)), B, cert, sing
                )
        r = _branch_and_bound(poly, lo, hi, -1.0, rel_tol, max_boxes, abs_tol=abs_tol**2)
        r.upper += delta  # of -P: min P >= -r.upper
    if not r.converged:
        raise ConfigError(
            f"certify_min: no singularity was verified and the bound did not reach rel_tol {rel_tol:g} within "
            f"{max_boxes:,} boxes; the box probably holds a singularity (try a smaller box)"
        )
    # r maximises -P: min P in [-r.upper, -r.lower]
    q = _full_q(poly, r.x, B)
    cert = Certificate(
        _bound_text(notes) + " (applied to -w^2)", r.boxes, r.pruned, r.remaining, r.depth, r.evaluations,
        time.perf_counter() - t0, threads, _rounding(poly), poly.summary(),
    )  # fmt: skip
    return CertifiedExtreme(
        "min",
        math.sqrt(max(-r.upper, 0.0)),
        math.sqrt(max(-r.lower, 0.0)),
        q,
        float(arm.manipulability(q)),
        B,
        cert,
    )


# --------------------------------------------------------------------------- singularities
@dataclass(frozen=True, eq=False)
class _JacobianModel:
    """J(q) (6, n) at fixed joints 1 and n as exact multi-affine trigonometric polynomials."""

    joints: tuple[int, ...]  # the modelled joints (0-based)
    coef: NDArray[np.float64]  # (6, n, 3, ..., 3) real coefficients over basis (1, cos, sin) per joint
    eps: float  # |model - J| <= eps for every entry and every q (also for dJ/dq)
    q: NDArray[np.float64]  # the fixed configuration (the other joints)


def _jacobian_model(arm: Arm, q: NDArray[np.float64]) -> _JacobianModel:
    n = arm.n
    joints = tuple(range(1, n - 1))
    g = 2.0 * np.pi * np.arange(3) / 3
    axes = [g if j in joints else np.array([q[j]]) for j in range(n)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, n)
    J = arm.jacobian(Q, check_limits=False).reshape([len(a) for a in axes] + [6, n])
    J2 = arm.jacobian(Q, frame="body", check_limits=False)
    # the two frames differ by a rotation: compare norms of columns as an independent float route
    e = float(np.abs(np.linalg.norm(J.reshape(-1, 6, n), axis=1) - np.linalg.norm(J2, axis=1)).max())
    grid_err = max(10.0 * e, 64.0 * U * float(np.abs(J).max()))
    J = J.reshape([3] * len(joints) + [6, n])
    c = np.fft.fftn(J, axes=tuple(range(len(joints)))) / 3 ** len(joints)
    W, _, _ = _real_transform(3, [0, 1])
    for a in range(len(joints)):
        c = np.moveaxis(np.tensordot(W, c, axes=([1], [a])), 0, a)
    coef = np.moveaxis(np.ascontiguousarray(c.real), [-2, -1], [0, 1])
    # |model - J| (and |d model/dq - dJ/dq|: frequencies <= 1) <= sum |coefficient errors| <= sqrt(3^d) x the
    # grid error (Parseval), plus the FFT's rounding; x 2 for the real transform, with room
    eps = 2.0 * math.sqrt(J[..., 0, 0].size) * (grid_err + 5.0 * len(joints) * U * float(np.abs(J).max()))
    return _JacobianModel(joints, coef, eps, q.copy())


def _iv_jacobian(
    model: _JacobianModel, X: dict[int, Any], iv: Any, deriv: int | None = None
) -> list[list[Any]]:
    """Interval J (6 x n) (or dJ/dq_deriv) with the modelled joints in X (interval) or at model.q."""
    basis = []
    for j in model.joints:
        x = X.get(j, iv.mpf(float(model.q[j])))
        b = [iv.mpf(1), iv.cos(x), iv.sin(x)]
        if deriv == j:
            b = [iv.mpf(0), -iv.sin(x), iv.cos(x)]
        basis.append(b)
    coef = model.coef
    out = []
    rad = iv.mpf([-model.eps, model.eps])
    for r in range(6):
        row = []
        for col in range(coef.shape[1]):
            T: Any = coef[r, col]
            vals = [iv.mpf(float(v)) for v in T.ravel()]
            size = len(vals)
            for b in basis:  # contract the first axis
                size //= 3
                vals = [
                    vals[k] * b[0] + vals[size + k] * b[1] + vals[2 * size + k] * b[2] for k in range(size)
                ]
            row.append(vals[0] + rad)
        out.append(row)
    return out


def verify_singularity(
    arm: Arm, q: ArrayLike, box: ArrayLike | None = None, radius: float | None = None, max_move: float = 0.05
) -> SingularityCertificate:
    """Verify a singular configuration near q (n,) by the Krawczyk test (mpmath interval arithmetic).

    Unknowns: two joints (chosen for the best-conditioned system) and u (6,); equations: J(q)^T u = 0
    (n) and (u.u - 1) / 2 = 0; the other joints stay at the floats of q. A float Newton iteration first
    polishes (q, u) (u: the left singular vector of the smallest singular value); the verified box
    X = x +- r must then satisfy K(X) inside X. The polished joints may move at most ``max_move`` (rad)
    from q (so that a regular q is refused rather than traded for a far singularity).

    Raises:
        ConfigError: no pair of joints passes the test (q is not near a singularity).
    """
    import mpmath

    q0 = np.array(q, dtype=np.float64)
    B = _check_box(arm, box) if box is not None else np.array([arm.lower, arm.upper])
    n = arm.n
    model = _jacobian_model(arm, q0)

    def F_and_DF(qq: NDArray, u: NDArray, pair: tuple[int, int]) -> tuple[NDArray, NDArray]:
        J = arm.jacobian(qq, check_limits=False)
        F = np.concatenate([J.T @ u, [0.5 * (u @ u - 1.0)]])
        DF = np.zeros((n + 1, 8))
        Hs = arm.hessian(qq, check_limits=False)
        for k, j in enumerate(pair):
            DF[:n, k] = Hs[j].T @ u
        DF[:n, 2:] = J.T
        DF[n, 2:] = u
        return F, DF

    if n != 7:
        raise InputError(
            f"verify_singularity needs a 7-joint arm (8 equations in 8 unknowns), got {n} joints"
        )
    J0 = arm.jacobian(q0, check_limits=False)
    u0 = np.linalg.svd(J0)[0][:, -1]
    ranked = sorted(
        itertools.combinations(model.joints, 2),
        key=lambda p: -np.linalg.svd(F_and_DF(q0, u0, p)[1], compute_uv=False)[-1],
    )
    iv = mpmath.iv
    iv.prec = 80
    for pair in ranked[:4]:
        qq, u = q0.copy(), u0.copy()
        for _ in range(8):  # float Newton
            F, DF = F_and_DF(qq, u, pair)
            try:
                step = np.linalg.solve(DF, -F)
            except np.linalg.LinAlgError:
                break
            qq[list(pair)] += step[:2]
            u = u + step[2:]
        if not (np.all(qq >= B[0]) and np.all(qq <= B[1])) or np.abs(qq - q0).max() > max_move:
            continue
        F, DF = F_and_DF(qq, u, pair)
        try:
            Y = np.linalg.inv(DF)
        except np.linalg.LinAlgError:
            continue
        model = _jacobian_model(arm, qq)
        x = np.concatenate([qq[list(pair)], u])
        Fx = _iv_F(model, pair, [iv.mpf(float(v)) for v in x], iv)  # F at the point (the model's error)
        Yi = [[iv.mpf(float(Y[i, k])) for k in range(8)] for i in range(8)]
        YF = [sum((Yi[i][k] * Fx[k] for k in range(8)), iv.mpf(0)) for i in range(8)]
        for r in [radius] if radius is not None else [1e-10, 1e-8, 1e-6]:
            X = [iv.mpf([float(v) - r, float(v) + r]) for v in x]
            DFX = _iv_DF(model, pair, X, iv)  # F' over X
            ok = True
            worst = 0.0
            for i in range(8):
                acc = iv.mpf(float(x[i])) - YF[i]
                for k in range(8):
                    m = (iv.mpf(1) if i == k else iv.mpf(0)) - sum(
                        (Yi[i][m_] * DFX[m_][k] for m_ in range(8)), iv.mpf(0)
                    )
                    acc += m * (X[k] - iv.mpf(float(x[k])))
                if not (acc.a > X[i].a and acc.b < X[i].b):
                    ok = False
                    break
                worst = max(worst, max(abs(float(acc.a) - x[i]), abs(float(acc.b) - x[i])) / r)
            if not ok:
                continue
            a, b = pair
            qbox = np.array([[float(X[0].a), float(X[0].b)], [float(X[1].a), float(X[1].b)]])
            if np.any(qbox[:, 0] < B[0, [a, b]]) or np.any(qbox[:, 1] > B[1, [a, b]]):
                break
            return SingularityCertificate(
                qq, (a, b), qbox, u / np.linalg.norm(u), r, float(worst),
                "Krawczyk test K(X) in int(X) for F = [J^T u; (u.u - 1)/2] in 8 unknowns (two joints, u), "
                "mpmath iv at 80 bits; J from its exact multi-affine trigonometric model with entry "
                f"error {model.eps:.2g}",
            )  # fmt: skip
    raise ConfigError(f"no verified singular configuration near q = {np.round(q0, 6).tolist()}")


def _iv_F(model: _JacobianModel, pair: tuple[int, int], x: list[Any], iv: Any) -> list[Any]:
    J = _iv_jacobian(model, {pair[0]: x[0], pair[1]: x[1]}, iv)
    u = x[2:]
    n = len(J[0])
    F = [sum((J[r][c] * u[r] for r in range(6)), iv.mpf(0)) for c in range(n)]
    F.append((sum((ui * ui for ui in u), iv.mpf(0)) - 1) / 2)
    return F


def _iv_DF(model: _JacobianModel, pair: tuple[int, int], X: list[Any], iv: Any) -> list[list[Any]]:
    at = {pair[0]: X[0], pair[1]: X[1]}
    J = _iv_jacobian(model, at, iv)
    dJ = [_iv_jacobian(model, at, iv, deriv=j) for j in pair]
    u = X[2:]
    n = len(J[0])
    rows = []
    for c in range(n):
        row = [sum((dJ[k][r][c] * u[r] for r in range(6)), iv.mpf(0)) for k in range(2)]
        row += [J[r][c] for r in range(6)]
        rows.append(row)
    rows.append([iv.mpf(0), iv.mpf(0), *u])
    return rows


# --------------------------------------------------------------------------- joint maps
def certified_joint_map(
    arm: Arm,
    joint: int,
    values: ArrayLike,
    rel_tol: float = 1e-6,
    box: ArrayLike | None = None,
    workers: int | None = None,
    worst: bool = True,
) -> CertifiedJointMap:
    """The thesis's "best and worst w with joint i fixed" maps, certified.

    Args:
        joint: the fixed joint, 0-based.
        values: its values (m,) (rad), inside the box.
        rel_tol: relative tolerance of each best value (and of each worst value that is not 0).
        box: the box of the other joints (None: the limits).
        worst: also certify the worst w (a verified singularity gives 0).
    """
    B = _check_box(arm, box)
    if isinstance(joint, bool) or not isinstance(joint, int | np.integer) or not 0 <= joint < arm.n:
        raise InputError(f"joint must be an integer between 0 and {arm.n - 1}, got {joint!r}")
    vals = np.atleast_1d(np.asarray(values, dtype=np.float64))
    bests: list[CertifiedExtreme] = []
    worsts: list[CertifiedExtreme] = []
    for v in vals:
        Bv = B.copy()
        if not B[0, joint] <= v <= B[1, joint]:
            raise InputError(f"joint {arm.joint_names[joint]} value {v:.6g} rad is outside its box")
        Bv[:, joint] = v
        bests.append(certify_max(arm, rel_tol, box=Bv, workers=workers))
        if worst:
            worsts.append(certify_min(arm, box=Bv, rel_tol=rel_tol, workers=workers))
    nanv = np.full(len(vals), np.nan)
    return CertifiedJointMap(
        joint,
        vals,
        np.array([b.lower for b in bests]),
        np.array([b.upper for b in bests]),
        np.array([w.lower for w in worsts]) if worst else nanv,
        np.array([w.upper for w in worsts]) if worst else nanv,
        bests,
        worsts,
    )
