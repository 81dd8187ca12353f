"""The manipulability measures of a Jacobian: w (2.4), the ellipsoid (2.5)-(2.7), d(m) (2.6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.stats import ortho_group

import baxter_redundancy as br

prop = settings(max_examples=60, deadline=None)
EPS = np.finfo(float).eps


def matrices(m: int | None = None) -> st.SearchStrategy[np.ndarray]:
    """Random m x n matrices, 1 <= m <= n <= 8, entries in [-2, 2] (m random if None)."""

    @st.composite
    def draw(d: st.DrawFn) -> np.ndarray:
        mm = m if m is not None else d(st.integers(1, 7))
        n = d(st.integers(mm, 8))
        return d(hnp.arrays(np.float64, (mm, n), elements=st.floats(-2.0, 2.0, allow_nan=False)))

    return draw()


def rel_close(
    a: float | np.ndarray,
    b: float | np.ndarray,
    A: np.ndarray,
    c: float = 50.0,
    p: int = 1,
    floor_factor: float = 1e-14,
) -> None:
    """Agreement to c eps kappa(A)^p relative, or to the 1e-16 |A|^m rounding floor of w."""
    A = np.asarray(A)
    s = np.linalg.svd(A, compute_uv=False)
    kappa = np.minimum(s[..., 0] / np.maximum(s[..., -1], 1e-300), 1e100)
    floor = floor_factor * np.maximum(s[..., 0], 1.0) ** A.shape[-2]
    tol = np.minimum(c * EPS * kappa**p, 1.0) * np.abs(b) + floor
    assert np.all(np.abs(np.asarray(a) - np.asarray(b)) <= tol), (a, b, kappa)


# ---- known values ------------------------------------------------------------------


def test_known_values() -> None:
    D = np.diag([2.0, 3.0, 0.5])
    assert br.manipulability(D) == pytest.approx(3.0, rel=1e-15)
    assert br.condition_number(D) == pytest.approx(6.0, rel=1e-15)
    assert br.min_singular_value(D) == pytest.approx(0.5, rel=1e-15)
    np.testing.assert_allclose(br.singular_values(D), [3.0, 2.0, 0.5], rtol=1e-15)
    assert br.ellipsoid_volume(D) == pytest.approx(4 / 3 * math.pi * 3.0, rel=1e-14)
    # a 2x3 with a zero column: w = |det of the nonzero 2x2|
    J = np.array([[1.0, 2.0, 0.0], [3.0, 4.0, 0.0]])
    assert br.manipulability(J) == pytest.approx(2.0, rel=1e-14)
    # a row vector: w = its norm
    assert br.manipulability(np.array([[3.0, 4.0, 0.0, 0.0]])) == pytest.approx(5.0, rel=1e-15)
    assert isinstance(br.manipulability(D), float)


def test_rank_deficient_is_zero_not_nan() -> None:
    Z = np.zeros((6, 7))
    assert br.manipulability(Z) == 0.0
    assert br.condition_number(Z) == math.inf
    assert br.min_singular_value(Z) == 0.0
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    J[4] = 2.0 * J[1] - J[0]  # dependent rows
    w = br.manipulability(J)
    assert 0.0 <= w < 1e-13 * np.linalg.norm(J, 2) ** 6
    J[5] = 0.0
    assert br.manipulability(J) == 0.0 or br.manipulability(J) < 1e-13
    assert not math.isnan(br.manipulability(J))


@pytest.mark.parametrize("m", range(1, 8))
def test_ellipsoid_volume_is_ball_volume_times_w(m: int, rng: np.random.Generator) -> None:
    J = rng.normal(size=(10, m, 7))
    np.testing.assert_allclose(br.ellipsoid_volume(J), br.ball_volume(m) * br.manipulability(J), rtol=1e-14)
    # volume of the image of the unit ball = d(m) * product of the semi-axes
    np.testing.assert_allclose(
        br.ellipsoid_volume(J), br.ball_volume(m) * np.prod(br.singular_values(J), axis=-1), rtol=1e-10
    )


@pytest.mark.parametrize("m", range(1, 21))
def test_ball_volume_formula(m: int) -> None:
    """The thesis's even/odd formulas (2.6) equal pi^(m/2) / Gamma(m/2 + 1)."""
    assert br.ball_volume(m) == pytest.approx(math.pi ** (m / 2) / math.gamma(m / 2 + 1), rel=1e-13)


def test_ball_volume_low_dimensions() -> None:
    assert br.ball_volume(1) == pytest.approx(2.0, rel=1e-15)
    assert br.ball_volume(2) == pytest.approx(math.pi, rel=1e-15)
    assert br.ball_volume(3) == pytest.approx(4 / 3 * math.pi, rel=1e-15)
    assert br.ball_volume(6) == pytest.approx(math.pi**3 / 6, rel=1e-15)


def test_ball_volume_monte_carlo() -> None:
    """d(6) against the fraction of the cube [-1, 1]^6 inside the unit ball (independent)."""
    x = np.random.default_rng(11).uniform(-1, 1, size=(400_000, 6))
    frac = np.mean(np.sum(x * x, axis=1) <= 1.0)
    se = math.sqrt(frac * (1 - frac) / len(x)) * 2**6
    assert abs(frac * 2**6 - br.ball_volume(6)) < 5 * se


# ---- properties --------------------------------------------------------------------


@prop
@given(J=matrices())
def test_w_is_product_of_singular_values_and_sqrt_det(J: np.ndarray) -> None:
    w = br.manipulability(J)
    assert w >= 0 and not math.isnan(w)
    rel_close(np.prod(np.linalg.svd(J, compute_uv=False)), w, J)
    # det(J J^T) carries an absolute rounding error ~ eps sigma_1^(2m), so its square
    # root is only good to ~ sqrt(eps) sigma_1^m near rank loss (it is the reference
    # that is inaccurate there, not w).
    rel_close(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)), w, J, p=2, floor_factor=1e-7)


@prop
@given(J=matrices(), c=st.floats(0.1, 10.0))
def test_w_scales_as_c_to_the_m(J: np.ndarray, c: float) -> None:
    # the rounding floor of w scales with the larger of J and c J
    rel_close(br.manipulability(c * J), c ** J.shape[0] * br.manipulability(J), max(c, 1.0) * J)


@prop
@given(J=matrices(), seed=st.integers(0, 2**32 - 1))
def test_w_invariant_under_orthogonal_maps(J: np.ndarray, seed: int) -> None:
    """w(U J V) = w(J) for orthogonal U (m x m) and V (n x n)."""
    m, n = J.shape
    rs = np.random.RandomState(seed)
    U = ortho_group.rvs(m, random_state=rs) if m > 1 else np.array([[-1.0]])
    V = ortho_group.rvs(n, random_state=rs) if n > 1 else np.array([[-1.0]])
    rel_close(br.manipulability(U @ J @ V), br.manipulability(J), J)


@prop
@given(J=matrices(6))
def test_ellipsoid_axes(J: np.ndarray) -> None:
    """J J^T U = U diag(sigma^2), U orthogonal, sigma descending and = singular_values."""
    s, U = br.ellipsoid_axes(J)
    np.testing.assert_allclose(U.T @ U, np.eye(6), atol=1e-12)
    scale = max(1.0, s[0] ** 2)
    np.testing.assert_allclose(J @ J.T @ U, U * s**2, atol=1e-12 * scale)
    assert np.all(np.diff(s) <= 0)
    np.testing.assert_allclose(s, br.singular_values(J), rtol=0, atol=1e-12 * max(1.0, s[0]))
    assert br.min_singular_value(J) == pytest.approx(s[-1], abs=1e-12 * max(1.0, s[0]))


def test_batched_shapes_and_values(rng: np.random.Generator) -> None:
    J = rng.normal(size=(3, 4, 6, 7))
    w = br.manipulability(J)
    assert w.shape == (3, 4)
    for i in range(3):
        for k in range(4):
            assert w[i, k] == pytest.approx(br.manipulability(J[i, k]), rel=1e-15)
    assert br.condition_number(J).shape == (3, 4)
    assert br.min_singular_value(J).shape == (3, 4)
    assert br.singular_values(J).shape == (3, 4, 6)
    s, U = br.ellipsoid_axes(J)
    assert s.shape == (3, 4, 6) and U.shape == (3, 4, 6, 6)
    np.testing.assert_allclose(br.condition_number(J), s[..., 0] / s[..., -1], rtol=1e-14)


def test_axes_selection(arm: br.Arm, rng: np.random.Generator) -> None:
    """axes="trans"/"rot" use rows 0-2 / 3-5; the arm's path agrees with the function's."""
    Q = rng.uniform(arm.lower, arm.upper, size=(50, 7))
    J = arm.jacobian(Q)
    for axes, rows in (("trans", slice(0, 3)), ("rot", slice(3, 6))):
        np.testing.assert_array_equal(arm.jacobian(Q, axes=axes), J[:, rows])
        w = br.manipulability(J, axes=axes)
        np.testing.assert_allclose(
            w, np.sqrt(np.linalg.det(J[:, rows] @ np.swapaxes(J[:, rows], 1, 2))), rtol=1e-9
        )
        np.testing.assert_allclose(arm.manipulability(Q, axes=axes), w, rtol=1e-14)
        np.testing.assert_allclose(br.ellipsoid_volume(J, axes=axes), 4 / 3 * math.pi * w, rtol=1e-14)
        np.testing.assert_allclose(
            br.singular_values(J, axes=axes), br.singular_values(J[:, rows]), rtol=1e-14
        )
    # the rotational rows are 7 unit joint axes: tr(Jw Jw^T) = 7, so by AM-GM on the
    # eigenvalues w_rot <= (7/3)^(3/2); and (with these random q) w_rot > 0
    w_rot = br.manipulability(J, axes="rot")
    np.testing.assert_allclose(
        np.trace(J[:, 3:] @ np.swapaxes(J[:, 3:], 1, 2), axis1=1, axis2=2), 7.0, rtol=1e-14
    )
    assert np.all(w_rot <= (7 / 3) ** 1.5) and np.all(w_rot > 0)


def test_trans_w_depends_on_tool_point(left: br.Arm) -> None:
    """Unlike the 6D w, the translational w does change with the tool point (a test that can fail)."""
    q = left.pose("neutral")
    w_hand = left.manipulability(q, axes="trans")
    w_grip = br.baxter.left_arm(tool="electric_gripper").manipulability(q, axes="trans")
    assert abs(w_hand - w_grip) > 1e-4 * w_hand
    assert left.manipulability(q) == pytest.approx(
        br.baxter.left_arm(tool="electric_gripper").manipulability(q), rel=1e-12
    )


def test_polynomial_sincos_within_one_ulp_of_libm() -> None:
    """The vectorisable sincos of the batched kernel agrees with libm to 1 ulp."""
    from numba import njit

    from baxter_redundancy.kinematics import _manipulability_kernels

    @njit
    def evaluate(x, s, c):
        for i in range(x.size):
            s[i], c[i] = _manipulability_kernels.sincos(x[i])

    for span in (4.0, 100.0, 1e5):
        x = np.random.default_rng(3).uniform(-span, span, 100_001)
        s, c = np.empty_like(x), np.empty_like(x)
        evaluate(x, s, c)
        assert np.max(np.abs(s - np.sin(x))) <= np.spacing(1.0)
        assert np.max(np.abs(c - np.cos(x))) <= np.spacing(1.0)
