"""The test harness ``baxter_redundancy.testing``: finite differences and the contract checks."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import JointLimits, Manipulability, Objective, Posture, WeightedSum
from baxter_redundancy.testing import (
    ContractError,
    LimitReport,
    ObjectiveReport,
    TaskReport,
    check_limit,
    check_objective,
    check_task,
    numhess,
    numjac,
    numjac_pose,
    sample_configurations,
    singular_configurations,
)

ARM = br.baxter.left_arm()


# ---- numjac / numhess ------------------------------------------------------------------
def test_numjac_of_a_vector_function_is_batched_with_the_input_axis_last() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(-3, 3, size=(4, 5, 3))

    def f(x: np.ndarray) -> np.ndarray:  # (..., 3) -> (..., 2)
        return np.stack([np.sin(x[..., 0]) * x[..., 1], np.exp(0.3 * x[..., 2]) + x[..., 0] ** 3], -1)

    J = numjac(f, X)
    assert J.shape == (4, 5, 2, 3)
    x0, x1, x2 = X[..., 0], X[..., 1], X[..., 2]
    exact = np.zeros_like(J)
    exact[..., 0, 0], exact[..., 0, 1] = np.cos(x0) * x1, np.sin(x0)
    exact[..., 1, 0], exact[..., 1, 2] = 3 * x0**2, 0.3 * np.exp(0.3 * x2)
    err = {m: np.abs(numjac(f, X, method=m) - exact).max() for m in ("forward", "central", "richardson")}
    assert err["richardson"] < 1e-10 and err["central"] < 1e-8 and err["forward"] < 1e-5
    assert err["richardson"] < err["central"] < err["forward"]  # the stencils rank as their orders
    np.testing.assert_allclose(numjac(f, X[1, 2]), J[1, 2], rtol=0, atol=0)  # one point = its batch row


def test_numjac_step_scales_with_the_coordinate() -> None:
    # at x = 1e6 an absolute step of 6e-6 leaves only ~5 digits of d(x^3)/dx; the relative step keeps 10
    x = np.array([1e6, 2.0])
    J = numjac(lambda y: y**3, x)
    np.testing.assert_allclose(np.diag(J), 3 * x**2, rtol=1e-9)
    assert J[0, 1] == J[1, 0] == 0.0


def test_numjac_refuses_bad_arguments() -> None:
    with pytest.raises(ValueError, match="method must be one of"):
        numjac(np.sin, np.zeros(2), method="backward")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="eps must be a positive finite number, got 0"):
        numjac(np.sin, np.zeros(2), eps=0)


def test_numhess_of_a_scalar_function() -> None:
    A = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, -0.3], [0.0, -0.3, 4.0]])
    X = np.random.default_rng(2).normal(size=(6, 3))

    def f(x: np.ndarray) -> np.ndarray:
        return 0.5 * np.einsum("...i,ij,...j->...", x, A, x) + np.sin(x[..., 0])

    H = numhess(f, X)
    exact = np.broadcast_to(A, (6, 3, 3)).copy()
    exact[:, 0, 0] -= np.sin(X[:, 0])
    assert H.shape == (6, 3, 3)
    np.testing.assert_allclose(H, exact, atol=1e-7)


# ---- the arm's derivatives through the harness ----------------------------------------
@pytest.mark.parametrize("frame", ["base", "body", "tool"])
def test_arm_derivatives_against_the_harness(frame: str) -> None:
    Q = sample_configurations(ARM, 10, rng=3)
    pose_frame = "base" if frame == "tool" else frame
    J_fd = numjac_pose(lambda x: ARM.fk(x, frame=pose_frame, check_limits=False), Q, body=frame == "tool")
    assert np.abs(ARM.jacobian(Q, frame=frame) - J_fd).max() < 1e-8
    H_fd = np.moveaxis(numjac(lambda x: ARM.jacobian(x, frame=frame, check_limits=False), Q), -1, 1)
    assert np.abs(ARM.hessian(Q, frame=frame) - H_fd).max() < 1e-8
    xi_fd = numjac(lambda x: ARM.manipulability(x, check_limits=False), Q, method="richardson")
    assert np.abs(ARM.manipulability_gradient(Q) - xi_fd).max() < 1e-10


def test_sampled_and_singular_configurations() -> None:
    Q = sample_configurations(ARM, 30, rng=7)
    assert Q.shape == (30, 7)
    assert np.all(Q >= ARM.lower + 0.05) and np.all(Q <= ARM.upper - 0.05)
    assert br.min_singular_value(ARM.jacobian(Q)).min() > 0.02
    np.testing.assert_array_equal(Q, sample_configurations(ARM, 30, rng=7))  # fixed seed, same configurations
    S = singular_configurations(ARM)
    assert S.shape == (8, 7) and np.all(S >= ARM.lower) and np.all(S <= ARM.upper)
    assert br.min_singular_value(ARM.jacobian(S[1])) < 1e-12  # stretched straight: exact rank loss
    assert S[2, 5] == 0.0 and S[3, 3] == 0.0
    np.testing.assert_array_equal(S[4], ARM.lower)
    np.testing.assert_array_equal(S[5], ARM.upper)


# ---- objectives ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "obj",
    [
        Manipulability(),
        Posture(np.linspace(-0.5, 0.5, 7), np.linspace(0.5, 2.0, 7)),
        JointLimits(),
        WeightedSum([(1.0, Manipulability()), (0.3, JointLimits()), (2.0, Posture(np.zeros(7)))]),
    ],
)
@pytest.mark.parametrize("side", ["left", "right"])
def test_package_objectives_pass_the_contract(obj: Objective, side: str) -> None:
    report = check_objective(obj, br.baxter.arm(side), rng=11)
    assert isinstance(report, ObjectiveReport)
    assert report.configurations == 20 and report.special_configurations == 8
    assert report.max_gradient > 1e-2 and report.max_gradient_error < 1e-8
    assert report.max_batch_mismatch <= 1e-12


class Scaled(Objective):
    """Manipulability whose gradient is off by a factor."""

    name = "scaled"

    def __init__(self, factor: float) -> None:
        self.factor = factor

    def value(self, arm, q):
        return Manipulability().value(arm, q)

    def gradient(self, arm, q):
        return self.factor * Manipulability().gradient(arm, q)


def test_a_gradient_off_by_one_percent_fails() -> None:
    assert check_objective(Scaled(1.0), ARM).max_gradient_error < 1e-9
    with pytest.raises(
        ContractError, match=r"objective 'scaled': gradient\[\d\] = .* finite differences give"
    ):
        check_objective(Scaled(1.01), ARM)
    with pytest.raises(AssertionError):  # what a test runner reports as a failure
        check_objective(Scaled(1.01), ARM)
    assert issubclass(ContractError, br.BaxterRedundancyError)


class LogManipulability(Objective):
    """log w: exact derivative, but -inf at a singular configuration."""

    name = "log_w"

    def value(self, arm, q):
        with np.errstate(divide="ignore"):
            return np.log(arm.manipulability(q, check_limits=False))

    def gradient(self, arm, q):
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.asarray(arm.manipulability(q, check_limits=False))
            return arm.manipulability_gradient(q, check_limits=False) / w[..., None]


class Unbatched(Objective):
    """Correct for one configuration, wrong for a batch (sums over everything)."""

    name = "unbatched"

    def value(self, arm, q):
        return np.asarray(-0.5 * np.sum(np.square(q)))

    def gradient(self, arm, q):
        return -np.asarray(q, dtype=float)


def test_non_finite_and_mis_shaped_objectives_fail() -> None:
    with pytest.raises(ContractError, match=r"objective 'log_w': value .* not finite at q = "):
        check_objective(LogManipulability(), ARM, rtol=1e-5)
    with pytest.raises(
        ContractError, match=r"objective 'unbatched': value of 20 configurations has shape \(\)"
    ):
        check_objective(Unbatched(), ARM)


# ---- tasks -----------------------------------------------------------------------------
class PositionTask:
    """Hand-made 3D task: error = tool position, jacobian its derivative (scale: break it)."""

    dimension = 3

    def __init__(self, arm: br.Arm, scale: float = 1.0) -> None:
        self.arm, self.scale = arm, scale

    def error(self, q):
        return self.arm.fk(q, check_limits=False)[..., :3, 3]

    def jacobian(self, q):
        J = self.arm.jacobian(q, check_limits=False)[..., :3, :].copy()
        J[..., 2, 3] *= self.scale
        return J


class TrackingTask:
    """Error = target - current (takes ``(arm, q)``); jacobian = d(current)/dq, so sign=-1."""

    dimension = 6
    name = "tracking"

    def __init__(self, target: np.ndarray) -> None:
        self.target = target

    def error(self, arm, q):
        T = arm.fk(q, check_limits=False)
        return np.concatenate([self.target - T[..., :3, 3], -T[..., :3, 2]], axis=-1)  # z axis: smooth

    def jacobian(self, arm, q):
        T, J = arm.fk(q, check_limits=False), arm.jacobian(q, check_limits=False)
        z = T[..., :3, 2]
        # d z / dq = omega x z = -[z]x omega
        zx = np.zeros(z.shape + (3,))
        zx[..., 0, 1], zx[..., 0, 2], zx[..., 1, 2] = -z[..., 2], z[..., 1], -z[..., 0]
        zx = zx - np.swapaxes(zx, -1, -2)
        return np.concatenate([J[..., :3, :], -zx @ J[..., 3:, :]], axis=-2)


def test_tasks_pass_or_fail_the_contract() -> None:
    report = check_task(PositionTask(ARM), ARM)
    assert isinstance(report, TaskReport) and report.configurations == 20
    assert report.max_jacobian > 0.1 and report.max_jacobian_error < 1e-8
    assert check_task(TrackingTask(np.array([0.6, 0.2, 0.1])), ARM, sign=-1.0).max_jacobian_error < 1e-8
    with pytest.raises(ContractError, match=r"task 'PositionTask': jacobian\[2, 3\]"):
        check_task(PositionTask(ARM, scale=1.01), ARM)
    with pytest.raises(ContractError, match="task 'tracking': jacobian"):
        check_task(TrackingTask(np.zeros(3)), ARM)  # the sign forgotten
    bad = PositionTask(ARM)
    bad.dimension = 6  # type: ignore[misc]
    with pytest.raises(
        ContractError, match=r"error of 20 configurations has shape \(20, 3\), expected \(20, 6\)"
    ):
        check_task(bad, ARM)


# ---- limits ----------------------------------------------------------------------------
class SpeedLimit:
    """|qdot_i| <= vmax_i: the box and the 2n inequalities [I; -I] qdot <= [vmax; vmax]."""

    name = "speed"

    def __init__(self, vmax: np.ndarray, drop_row: int | None = None, tighten: float = 0.0) -> None:
        self.vmax, self.drop_row, self.tighten = np.asarray(vmax, float), drop_row, tighten

    def bounds(self, q):
        return -self.vmax, self.vmax

    def inequalities(self, q):
        n = len(self.vmax)
        G, h = np.vstack([np.eye(n), -np.eye(n)]), np.r_[self.vmax, self.vmax] - self.tighten
        if self.drop_row is not None:
            G, h = np.delete(G, self.drop_row, 0), np.delete(h, self.drop_row)
        return G, h


class LookAhead:
    """The joint-limit look-ahead: q + qdot dt stays within the limits (takes ``(arm, q)``)."""

    def __init__(self, dt: float, offset: float = 0.0) -> None:
        self.dt, self.offset = dt, offset

    def bounds(self, arm, q):
        return (arm.lower - q) / self.dt + self.offset, (arm.upper - q) / self.dt + self.offset

    def inequalities(self, arm, q):
        lo, up = self.bounds(arm, q)
        return np.vstack([np.eye(7), -np.eye(7)]), np.r_[up, -lo]


def test_limits_pass_or_fail_the_contract() -> None:
    vmax = np.asarray(ARM.velocity_limits)
    report = check_limit(SpeedLimit(vmax), ARM)
    assert isinstance(report, LimitReport)
    assert report.configurations == 28 and report.inequalities == 28 * 14
    assert report.max_box_violation == 0.0 and report.outside_points_accepted == 0
    assert check_limit(LookAhead(0.01), ARM).max_box_violation <= 1e-12
    # inequalities tighter than the box: the closed form would break the QP's constraints
    with pytest.raises(ContractError, match=r"limit 'speed': the box .* reaches G\[0\] qdot"):
        check_limit(SpeedLimit(vmax, tighten=1e-3), ARM)
    # a row missing: the polytope is larger than the box
    with pytest.raises(ContractError, match="lies outside the box yet satisfies G qdot <= h"):
        check_limit(SpeedLimit(vmax, drop_row=3), ARM)
    assert check_limit(SpeedLimit(vmax, drop_row=3), ARM, exact=False).inequalities == 28 * 13
    # a box that forbids stopping (at a lower limit, an offset pushes the whole box positive)
    with pytest.raises(ContractError, match=r"limit 'LookAhead': joint \d box .* excludes qdot = 0"):
        check_limit(LookAhead(0.01, offset=-1.0), ARM)
