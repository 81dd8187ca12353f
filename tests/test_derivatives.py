"""Every analytic derivative against central finite differences (``baxter_redundancy.testing``).

Jacobian vs FK, Hessian vs Jacobian (frames base, body and tool), and the
manipulability gradient (3.5) vs w, at 50 random non-singular configurations per
arm and tool, fixed seed. Step h = 1e-6 max(1, |q_i|) rad: the central-difference truncation error
is O(h^2) ~ 1e-12 and the rounding error O(eps / h) ~ 1e-10, so an absolute
tolerance of 1e-7 on quantities of order 1 leaves a 1000x margin and still catches
any wrong term.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.conftest import random_q

import baxter_redundancy as br
from baxter_redundancy.testing import numjac, numjac_pose

H = 1e-6  # finite-difference step (relative: the step is H max(1, |q_i|) rad)
TOL = 1e-7  # absolute tolerance on J (m/rad, 1/rad-ish entries of order 1) and H
N = 50  # configurations per case
FRAMES = ("base", "body", "tool")

# A tool offset with a rotation, to exercise the tool point and the tool frame.
_c, _s = np.cos(0.7), np.sin(0.7)
T_ODD_TOOL = np.array(
    [[_c, 0.0, _s, 0.03], [0.0, 1.0, 0.0, -0.05], [-_s, 0.0, _c, 0.12], [0.0, 0.0, 0.0, 1.0]]
) @ np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


@pytest.fixture(params=["hand", "gripper", "odd_tool"])
def tooled(request: pytest.FixtureRequest, arm: br.Arm) -> br.Arm:
    if request.param == "odd_tool":
        return arm.with_tool(arm.T_flange_tool @ T_ODD_TOOL)
    return br.baxter.arm(arm.name, tool=request.param)


@pytest.fixture
def Q(arm: br.Arm, rng: np.random.Generator) -> np.ndarray:
    """N configurations inside the limits (margin 0.05 rad >> h), sigma_min(J) > 0.02."""
    cand = random_q(arm, rng, 20 * N, margin=0.05)
    smin = br.min_singular_value(arm.jacobian(cand))
    good = cand[smin > 0.02]
    assert len(good) >= N
    return good[:N]


def fd_jacobian(arm: br.Arm, Q: np.ndarray, frame: str) -> np.ndarray:
    """Geometric Jacobian (N, 6, 7) from FK alone, by central differences (tool frame: moving axes)."""
    pose_frame = "base" if frame == "tool" else frame
    return numjac_pose(
        lambda x: arm.fk(x, frame=pose_frame, check_limits=False), Q, body=frame == "tool", eps=H
    )


@pytest.mark.parametrize("frame", FRAMES)
def test_jacobian_is_derivative_of_fk(tooled: br.Arm, Q: np.ndarray, frame: str) -> None:
    J = tooled.jacobian(Q, frame=frame)
    J_fd = fd_jacobian(tooled, Q, frame)
    assert np.abs(J).max() > 0.1  # a meaningful comparison, not of zeros
    err = np.abs(J - J_fd).max()
    assert err < TOL, f"max |J - J_fd| = {err:.3g} ({frame} frame, tool {tooled.tool})"


@pytest.mark.parametrize("frame", FRAMES)
def test_hessian_is_derivative_of_jacobian(tooled: br.Arm, Q: np.ndarray, frame: str) -> None:
    Hs = tooled.hessian(Q, frame=frame)  # (N, 7, 6, 7)
    assert Hs.shape == (N, 7, 6, 7)
    # numjac gives dJ/dq as the last axis (N, 6, 7, 7); the Hessian's is axis 1
    H_fd = np.moveaxis(numjac(lambda x: tooled.jacobian(x, frame=frame, check_limits=False), Q, eps=H), -1, 1)
    assert np.abs(Hs).max() > 0.1
    err = np.abs(Hs - H_fd).max()
    assert err < TOL, f"max |H - H_fd| = {err:.3g} ({frame} frame, tool {tooled.tool})"


def test_single_configuration_hessian_matches_batch(tooled: br.Arm, Q: np.ndarray) -> None:
    for frame in FRAMES:
        np.testing.assert_allclose(
            tooled.hessian(Q[3], frame=frame), tooled.hessian(Q, frame=frame)[3], atol=1e-15
        )


def test_gradient_is_derivative_of_w(tooled: br.Arm, Q: np.ndarray) -> None:
    xi = tooled.manipulability_gradient(Q)  # (N, 7)
    xi_fd = numjac(lambda x: br.manipulability(tooled.jacobian(x, check_limits=False)), Q, eps=H)
    assert np.abs(xi).max() > 1e-2
    err = np.abs(xi - xi_fd).max()
    assert err < 1e-9, f"max |xi - xi_fd| = {err:.3g} (tool {tooled.tool})"


def test_gradient_equals_trace_formula(tooled: br.Arm, Q: np.ndarray) -> None:
    """dw/dq_i = w tr(J^+ dJ/dq_i) (Jacobi's formula for sqrt det(J J^T)), from the Hessian."""
    J = tooled.jacobian(Q)
    Hs = tooled.hessian(Q)
    w = br.manipulability(J)
    xi = w[:, None] * np.einsum("nij,nkji->nk", np.linalg.pinv(J), Hs)
    np.testing.assert_allclose(tooled.manipulability_gradient(Q), xi, rtol=0, atol=1e-12)


def test_state_is_consistent(tooled: br.Arm, Q: np.ndarray) -> None:
    """The fused state() agrees with fk, jacobian, manipulability and the gradient."""
    st = tooled.state(Q, gradient=True)
    np.testing.assert_allclose(st.T, tooled.fk(Q), atol=1e-14, rtol=0)
    np.testing.assert_allclose(st.J, tooled.jacobian(Q), atol=1e-14, rtol=0)
    np.testing.assert_allclose(st.w, br.manipulability(tooled.jacobian(Q)), rtol=1e-12, atol=0)
    np.testing.assert_allclose(st.xi, tooled.manipulability_gradient(Q), atol=1e-15, rtol=0)
    assert tooled.state(Q).xi is None
    one = tooled.state(Q[0], gradient=True)
    assert one.T.shape == (4, 4) and one.J.shape == (6, 7) and one.w.shape == () and one.xi.shape == (7,)
    np.testing.assert_allclose(one.xi, st.xi[0], atol=1e-15, rtol=0)
