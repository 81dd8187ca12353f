"""Property tests (hypothesis) for the invariants of the kinematics.

Strategies draw joint configurations inside the limits (or far outside them, with
``check_limits=False``), tool offsets (any translation and rotation) and arms.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import baxter_redundancy as br

SIDES = ("left", "right")
ARMS = {side: br.baxter.arm(side) for side in SIDES}
LOWER, UPPER = ARMS["left"].lower, ARMS["left"].upper
EPS = np.finfo(float).eps

# Per-test settings (not a global profile: other test modules keep their own).
prop = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# ---- strategies --------------------------------------------------------------------


def angles(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


q_in_limits = st.tuples(*(angles(lo, hi) for lo, hi in zip(LOWER, UPPER, strict=True))).map(np.array)
q_anywhere = st.tuples(*(angles(-50.0, 50.0) for _ in range(7))).map(np.array)
sides = st.sampled_from(SIDES)


@st.composite
def transforms(draw: st.DrawFn) -> np.ndarray:
    """Any rigid transform: translation within 1 m, rotation by any rotation vector."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(draw(st.tuples(*[angles(-np.pi, np.pi)] * 3))).as_matrix()
    T[:3, 3] = draw(st.tuples(*[angles(-1.0, 1.0)] * 3))
    return T


def close_w(a: np.ndarray | float, b: np.ndarray | float, J: np.ndarray, c: float = 10.0, p: int = 1) -> None:
    """a == b up to the forward error of w: relative 1e-12, or c eps kappa(J)^p if larger.

    The relative error of w from rounding in J grows with the condition number
    kappa(J): two backward-stable computations of w agree to ~eps kappa(J) (p = 1);
    through det(J J^T), whose condition number is kappa^2, to ~eps kappa^2 (p = 2).
    """
    a, b = np.asarray(a), np.asarray(b)
    kappa = np.asarray(br.condition_number(J))
    kappa = np.where(np.isfinite(kappa), kappa, 0.0)
    tol = np.maximum(1e-12, c * EPS * kappa**p) * np.abs(b) + 1e-15
    assert np.all(np.abs(a - b) <= tol), f"w {a} vs {b} (kappa {kappa})"


def blockdiag(R: np.ndarray) -> np.ndarray:
    B = np.zeros(R.shape[:-2] + (6, 6))
    B[..., :3, :3] = R
    B[..., 3:, 3:] = R
    return B


# ---- invariance of w ---------------------------------------------------------------


@prop
@given(side=sides, q=q_in_limits, T=transforms())
def test_w_invariant_to_tool_offset(side: str, q: np.ndarray, T: np.ndarray) -> None:
    """A tool offset moves the Jacobian's reference point (a block-triangular factor of
    determinant 1) and rotates its axes (an orthogonal factor): w is unchanged."""
    arm = ARMS[side]
    J = arm.jacobian(q)
    w = br.manipulability(J)
    for tooled in (arm.with_tool(T), br.baxter.arm(side, offset=T), br.baxter.arm(side, offset=T[:3, 3])):
        Jt = tooled.jacobian(q)
        assert not np.allclose(Jt[:3], J[:3]) or np.allclose(T[:3, 3], 0, atol=1e-3)
        close_w(br.manipulability(Jt), w, J)
        close_w(tooled.manipulability(q), w, J)
    for tool in ("gripper", "null_gripper", "electric_gripper"):
        close_w(br.baxter.arm(side, tool=tool).manipulability(q), w, J)


@prop
@given(side=sides, q=q_in_limits)
def test_w_invariant_to_reference_frame(side: str, q: np.ndarray) -> None:
    """J_body, J_tool = blockdiag(R, R) J_base with R orthogonal: w is unchanged."""
    arm = ARMS[side]
    J = arm.jacobian(q, frame="base")
    w = br.manipulability(J)
    for frame in ("body", "tool"):
        close_w(br.manipulability(arm.jacobian(q, frame=frame)), w, J)


@prop
@given(side=sides, q=q_in_limits, t1=angles(LOWER[0], UPPER[0]), t7=angles(LOWER[6], UPPER[6]))
def test_w_independent_of_theta1_and_theta7(side: str, q: np.ndarray, t1: float, t7: float) -> None:
    """w does not depend on theta_1 or theta_7.

    Joint 1 rotates the whole arm rigidly about z_0: J_base(q) = blockdiag(R, R) J
    with R = RotZ(theta_1) applied to the rest, an orthogonal factor. Joint 7 spins
    frame {7} about its own axis z_7: it moves neither the joint axes 1..7 nor the
    tool point relative to them, it only turns the tool frame, and w is independent
    of the frame the Jacobian is expressed in and of its reference point.
    The gradient's components 1 and 7 are therefore zero as well.
    """
    arm = ARMS[side]
    q2 = q.copy()
    q2[0], q2[6] = t1, t7
    J = arm.jacobian(q)
    close_w(br.manipulability(arm.jacobian(q2)), br.manipulability(J), J)
    close_w(arm.manipulability(q2), arm.manipulability(q), J)
    xi = arm.manipulability_gradient(q)
    # zero to rounding, which grows with the condition of J near a singularity (the gradient's
    # triangular solves): e.g. 1.2e-12 at sigma_min 4.4e-5 with |xi| 0.13
    s = np.linalg.svd(J, compute_uv=False)
    tol = 1e-13 + 16 * np.finfo(float).eps * (s[0] / s[-1]) * float(np.abs(xi).max())
    assert abs(xi[0]) < tol and abs(xi[6]) < tol


@prop
@given(side=sides, q=q_in_limits)
def test_body_jacobian_is_rotated_base_jacobian(side: str, q: np.ndarray) -> None:
    """Thesis (1.33): J_body = blockdiag(R_B0, R_B0) J_base; and J_tool with R_0T^T."""
    arm = ARMS[side]
    J = arm.jacobian(q)
    R_B0 = arm.T_body_base[:3, :3]
    np.testing.assert_allclose(arm.jacobian(q, frame="body"), blockdiag(R_B0) @ J, atol=1e-14, rtol=0)
    R_0T = arm.fk(q)[:3, :3]
    np.testing.assert_allclose(arm.jacobian(q, frame="tool"), blockdiag(R_0T.T) @ J, atol=1e-14, rtol=0)
    # the body pose is the mount times the base pose
    np.testing.assert_allclose(arm.fk(q, frame="body"), arm.T_body_base @ arm.fk(q), atol=1e-15, rtol=0)


@prop
@given(side=sides, q=q_in_limits)
def test_w_is_product_of_singular_values(side: str, q: np.ndarray) -> None:
    J = ARMS[side].jacobian(q)
    close_w(np.prod(np.linalg.svd(J, compute_uv=False)), br.manipulability(J), J, c=50.0)
    close_w(np.sqrt(np.linalg.det(J @ J.T)), br.manipulability(J), J, p=2)


# ---- the fast batched kernel -------------------------------------------------------


@prop
@given(side=sides, Q=st.lists(q_in_limits, min_size=1, max_size=40).map(np.array))
def test_fast_batched_w_equals_reference(side: str, Q: np.ndarray) -> None:
    arm = ARMS[side]
    J = arm.jacobian(Q)
    close_w(arm.manipulability(Q), br.manipulability(J), J)


@pytest.mark.parametrize("tool", ["hand", "gripper", "electric_gripper"])
@pytest.mark.parametrize("side", SIDES)
def test_fast_batched_w_many(side: str, tool: str, rng: np.random.Generator) -> None:
    """20000 configurations in limits, and 20000 far outside them, shapes kept."""
    arm = br.baxter.arm(side, tool=tool)
    Q = rng.uniform(arm.lower, arm.upper, size=(20, 1000, 7))
    w = arm.manipulability(Q)
    assert w.shape == (20, 1000)
    J = arm.jacobian(Q)
    close_w(w, br.manipulability(J), J)
    assert isinstance(arm.manipulability(Q[0, 0]), float)
    Q = rng.uniform(-100.0, 100.0, size=(20000, 7))
    J = arm.jacobian(Q, check_limits=False)
    close_w(arm.manipulability(Q, check_limits=False), br.manipulability(J), J)


# ---- singularities -----------------------------------------------------------------

# s1 = -90 deg and e0 = e1 = w0 = w1 = 0: the rotation axes take only two directions
# (the angular rows of J have rank 2), so J has rank 5 whatever s0 and w2 are.
SINGULAR_IN_LIMITS = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
# The same family with some of e0, e1, w0 at 180 deg (outside the limits).
SINGULAR_OUTSIDE = [
    np.array([0.0, -np.pi / 2, np.pi, 0.0, 0.0, 0.0, 0.0]),
    np.array([0.0, -np.pi / 2, 0.0, np.pi, 0.0, 0.0, 0.0]),
    np.array([0.0, -np.pi / 2, 0.0, 0.0, np.pi, 0.0, 0.0]),
]


def assert_w_sane(arm: br.Arm, Q: np.ndarray, check_limits: bool) -> np.ndarray:
    """All paths to w agree, are >= 0 and finite; the gradient is finite. Returns w."""
    J = arm.jacobian(Q, check_limits=check_limits)
    st_ = arm.state(Q, gradient=True, check_limits=check_limits)
    for w in (
        br.manipulability(J),
        arm.manipulability(Q, check_limits=check_limits),
        st_.w,
        br.ellipsoid_volume(J),
    ):
        w = np.asarray(w)
        assert np.all(np.isfinite(w)) and np.all(w >= 0)
    assert np.all(np.isfinite(st_.xi))
    assert np.all(np.isfinite(br.condition_number(J)) | (br.min_singular_value(J) == 0))
    return np.asarray(br.manipulability(J))


@prop
@given(side=sides, s0=angles(LOWER[0], UPPER[0]), w2=angles(LOWER[6], UPPER[6]), T=transforms())
def test_exact_singularity_gives_zero_w_not_nan(side: str, s0: float, w2: float, T: np.ndarray) -> None:
    q = SINGULAR_IN_LIMITS.copy()
    q[0], q[6] = s0, w2
    for arm in (ARMS[side], ARMS[side].with_tool(T)):
        J = arm.jacobian(q)
        assert np.linalg.svd(J[3:], compute_uv=False)[2] < 1e-15  # angular rank 2
        w = assert_w_sane(arm, q, check_limits=True)
        assert w < 1e-14
        assert arm.manipulability(q) < 1e-14
        assert br.min_singular_value(J) < 1e-14


@pytest.mark.parametrize("side", SIDES)
def test_exact_singularities_outside_limits(side: str) -> None:
    arm = ARMS[side]
    Q = np.array(SINGULAR_OUTSIDE)
    w = assert_w_sane(arm, Q, check_limits=False)
    assert np.all(w < 1e-14)
    assert np.all(arm.manipulability(Q, check_limits=False) < 1e-14)


@pytest.mark.parametrize("side", SIDES)
def test_elbow_and_wrist_zero_combinations_are_finite(side: str) -> None:
    """theta_4 = 0, theta_6 = 0 and both (stretched elbow / aligned wrist), with s1 at
    0 and -90 deg: w is >= 0 and finite and all paths agree. (With Baxter's offsets
    L1, L3, L5 these are not exact singularities, unlike in an offset-free arm.)"""
    arm = ARMS[side]
    rng = np.random.default_rng(5)
    Q = rng.uniform(arm.lower, arm.upper, size=(4, 50, 7))
    Q[0, :, 3] = 0.0
    Q[1, :, 5] = 0.0
    Q[2, :, 3] = Q[2, :, 5] = 0.0
    Q[3, :, 1:6] = 0.0
    Q[3, ::2, 1] = -np.pi / 2
    w = assert_w_sane(arm, Q, check_limits=True)
    J = arm.jacobian(Q)
    close_w(arm.manipulability(Q), w, J)


@prop
@given(side=sides, q=q_anywhere)
def test_w_never_nan_far_outside_limits(side: str, q: np.ndarray) -> None:
    assert_w_sane(ARMS[side], q, check_limits=False)


@pytest.mark.parametrize("side", SIDES)
def test_w_tends_to_zero_continuously_at_singularity(side: str) -> None:
    """Along a line into the singular configuration q*, w(q* + t d) ~ c |t|: it falls
    monotonically to the 1e-15 level and w/t converges (a simple rank drop)."""
    arm = ARMS[side]
    d = np.array([0.3, 0.5, -0.4, 0.6, 0.2, 0.7, -0.3])
    t = np.logspace(-1, -12, 23)
    q_star = SINGULAR_IN_LIMITS + np.array([0.2, 0, 0, 0, 0, 0, -0.4])
    Q = q_star + t[:, None] * d
    w = arm.manipulability(Q)
    w0 = arm.manipulability(q_star)
    assert w0 < 1e-15
    assert np.all(np.diff(w) < 0), "w must decrease towards the singularity"
    assert w[-1] < 1e-14
    ratio = w / t
    assert ratio[-1] > 1e-4  # a genuine first-order drop, not w == 0 everywhere
    np.testing.assert_allclose(ratio[8:], ratio[-1], rtol=1e-3)  # w/t converges for t <= 1e-5


# ---- frames and mirror -------------------------------------------------------------


@prop
@given(side=sides, q=q_in_limits)
def test_hand_tool_is_frame_7(side: str, q: np.ndarray) -> None:
    arm = ARMS[side]
    F = arm.frames(q)
    assert F.shape == (8, 4, 4)
    np.testing.assert_array_equal(F[0], np.eye(4))
    np.testing.assert_allclose(F[7], arm.fk(q), atol=1e-15, rtol=0)
    np.testing.assert_allclose(arm.frames(q, frame="body")[7], arm.fk(q, frame="body"), atol=1e-15, rtol=0)
    np.testing.assert_allclose(arm.frames(q, frame="body")[0], arm.T_body_base, atol=1e-15, rtol=0)
    # the gripper sits 25 mm along z_7
    Tg = br.baxter.arm(side, tool="gripper").fk(q)
    np.testing.assert_allclose(Tg[:3, 3], F[7, :3, 3] + 0.025 * F[7, :3, 2], atol=1e-15, rtol=0)
    # every frame is a proper rigid transform
    R = F[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


MIRROR_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # s0, e0, w0, w2 flip
M = np.diag([1.0, -1.0, 1.0, 1.0])  # reflection y -> -y of the body frame


@prop
@given(q=q_in_limits)
def test_right_arm_mirrors_left_in_body_frame(q: np.ndarray) -> None:
    """The URDF mounts are mirror images in y and the arms are identical chains:
    T_B,right(S q) = M T_B,left(q) M with S = diag(-1, 1, -1, 1, -1, 1, -1).

    (At q = 0 the axes of s0, e0, w0, w2 lie in the mirror plane, so they turn the
    other way; the axes of s1, e1, w1 are normal to it and keep their sense.) The
    flipped joints have symmetric limits, so S q is inside the limits too.
    """
    left, right = ARMS["left"], ARMS["right"]
    qs = MIRROR_SIGNS * q
    np.testing.assert_allclose(
        right.fk(qs, frame="body"), M @ left.fk(q, frame="body") @ M, atol=1e-14, rtol=0
    )
    close_w(right.manipulability(qs), left.manipulability(q), left.jacobian(q))
    np.testing.assert_allclose(right.lower, np.minimum(MIRROR_SIGNS * left.lower, MIRROR_SIGNS * left.upper))


def test_fast_batched_w_accurate_for_huge_angles(rng: np.random.Generator) -> None:
    """The three-part pi/2 reduction keeps sincos within 1 ulp far outside the limits."""
    arm = ARMS["left"]
    Q = rng.uniform(-1e4, 1e4, size=(20000, 7))
    J = arm.jacobian(Q, check_limits=False)
    close_w(arm.manipulability(Q, check_limits=False), br.manipulability(J), J)


@prop
@given(side=sides, q=q_in_limits)
def test_single_configuration_equals_batch(side: str, q: np.ndarray) -> None:
    """The one-call path for a single (7,) float64 configuration = row 0 of a batch of 1."""
    arm = ARMS[side]
    Q = q[None]
    for frame in ("base", "body"):
        np.testing.assert_allclose(arm.fk(q, frame=frame), arm.fk(Q, frame=frame)[0], atol=1e-15, rtol=0)
        np.testing.assert_allclose(
            arm.frames(q, frame=frame), arm.frames(Q, frame=frame)[0], atol=1e-15, rtol=0
        )
    for frame in ("base", "body", "tool"):
        np.testing.assert_allclose(
            arm.jacobian(q, frame=frame), arm.jacobian(Q, frame=frame)[0], atol=1e-15, rtol=0
        )
        np.testing.assert_allclose(
            arm.hessian(q, frame=frame), arm.hessian(Q, frame=frame)[0], atol=1e-14, rtol=0
        )
    s1, sb = arm.state(q, gradient=True), arm.state(Q, gradient=True)
    for a, b in zip(s1, sb, strict=True):
        np.testing.assert_allclose(a, b[0], atol=1e-15, rtol=0)
    close_w(arm.manipulability(q), arm.manipulability(Q)[0], arm.jacobian(q))
    np.testing.assert_allclose(arm.manipulability_gradient(q), arm.manipulability_gradient(Q)[0], atol=1e-15)
    # list input takes the general path and agrees too
    np.testing.assert_allclose(arm.jacobian(list(q)), arm.jacobian(q), atol=1e-15, rtol=0)
