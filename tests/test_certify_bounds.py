"""The box bounds of the certified search (analysis.certify) hold: bound >= the largest w^2 sampled
densely on random boxes, for each bound on its own (the grid bound, the Taylor bounds) and combined.

A bound that is not rigorous is worse than a slow one: these tests sample each box densely (its
corners, its centre and random points) and compare with the polynomial P and with the arm's own w^2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.analysis import _certify_kernels as K
from baxter_redundancy.analysis import certify as C


def _arm(name: str) -> br.Arm:
    return br.baxter.left_arm() if name == "baxter" else br.robots.load(name)


def _boxes(lo: np.ndarray, hi: np.ndarray, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n random boxes inside [lo, hi], half-widths log-uniform from 1e-4 to the whole range."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(lo, hi, size=(n, lo.size))
    h = np.exp(rng.uniform(math.log(1e-4), math.log(3.0), size=(n, 1))) * rng.uniform(0.1, 1.0, (n, lo.size))
    return np.maximum(c - h, lo), np.minimum(c + h, hi)


def _dense_max(
    poly: C.ManipulabilityPolynomial, lo: np.ndarray, hi: np.ndarray, m: int, seed: int, sign: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Largest sign * P (in storage order) over the corners, centre and m random points of each box."""
    rng = np.random.default_rng(seed)
    d = lo.shape[1]
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * d, indexing="ij")).reshape(d, -1).T
    t = np.vstack([corners, [[0.5] * d], rng.uniform(size=(m, d))])
    pts = lo[:, None, :] + t[None] * (hi - lo)[:, None, :]
    v = K.values(poly.coef, poly.shape, poly.off, poly.kind, poly.freq, *C._plan(d, 0)[:4],
                 np.ascontiguousarray(pts.reshape(-1, d)))  # fmt: skip
    return (sign * v).reshape(len(lo), -1).max(axis=1), pts


@pytest.mark.parametrize("name", ["baxter", "sawyer"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_grid_and_combined_bounds_hold(name: str, sign: float) -> None:
    arm = _arm(name)
    poly = C.manipulability_polynomial(arm)
    idx = list(poly.joints)
    lo0, hi0, _, _ = C._reduce_box(poly, arm.lower[idx].astype(float), arm.upper[idx].astype(float))
    grid = C._value_grid(poly, lo0, hi0, sign, points=1 << 18)  # coarser than the search's
    LO, HI = _boxes(lo0, hi0, 600, seed=5)
    args = C._kernel_args(poly, sign)
    e0 = poly.gamma * poly.S0 + poly.eps
    g = (grid.G, grid.shape, grid.X, grid.add, grid.M2)
    only_grid = K.bound_boxes_grid(*args, LO, HI, e0, poly.gamma, *g, math.inf)[:, 1]  # L = inf: grid only
    combined = K.bound_boxes_grid(*args, LO, HI, e0, poly.gamma, *g, -math.inf)[:, 1]
    taylor = K.bound_boxes(*args, LO, HI, e0, poly.gamma)[:, 1]
    top, pts = _dense_max(poly, LO, HI, 300, seed=6, sign=sign)
    assert np.all(only_grid >= top) and np.all(taylor >= top) and np.all(combined >= top)
    np.testing.assert_array_equal(combined, np.minimum(taylor, only_grid))
    # the grid bound is what makes wide boxes prunable: there it beats the Taylor bound
    wide = (HI - LO).min(axis=1) > 0.5
    assert wide.sum() > 5 and np.all(only_grid[wide] < taylor[wide])
    # the arm's own w^2 (not the polynomial) at the sample points, within P's error bound eps
    Q = np.zeros((50 * pts.shape[1], arm.n))
    Q[:, idx] = pts[:50].reshape(-1, lo0.size)
    w2 = np.asarray(arm.manipulability(Q, check_limits=False)) ** 2
    assert np.all((sign * w2).reshape(50, -1).max(axis=1) <= combined[:50] + poly.eps)
    # and the bounds are useful: on the smallest boxes the bound is close above the sampled maximum
    small = (HI - LO).max(axis=1) < 1e-3
    assert small.sum() > 20 and np.median(combined[small] - top[small]) < 1e-7 * poly.S0


def test_grid_cells_cover_the_box() -> None:
    """The vertex range of a box: the stored coordinates around it, exact float comparisons."""
    X = np.array([[0.0, 0.1, 0.2, 0.30000000000000004, 0.4]])
    G = np.arange(5.0)
    shape = np.array([5], np.int64)
    ilo, ihi = np.empty(1, np.int64), np.empty(1, np.int64)
    for a, b, want in [(0.0, 0.0, 0.0), (0.05, 0.1, 1.0), (0.1, 0.1, 1.0), (0.1, 0.30000000000000004, 3.0),
                       (0.2, 0.3, 3.0), (0.35, 0.4, 4.0), (0.0, 0.4, 4.0)]:  # fmt: skip
        got = K._grid_max(G, shape, X, np.array([a]), np.array([b]), ilo, ihi)
        assert got == want, (a, b, got)
        assert X[0, ilo[0]] <= a and X[0, ihi[0]] >= b
