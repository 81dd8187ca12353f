"""Bad input is refused with the package's own errors, and the messages say what is wrong."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import baxter_redundancy as br

# Every entry point that takes joint configurations: name -> call(arm, q, **kw).
METHODS: dict[str, Callable[..., Any]] = {
    "fk": lambda arm, q, **kw: arm.fk(q, **kw),
    "fk_body": lambda arm, q, **kw: arm.fk(q, frame="body", **kw),
    "frames": lambda arm, q, **kw: arm.frames(q, **kw),
    "jacobian": lambda arm, q, **kw: arm.jacobian(q, **kw),
    "jacobian_tool": lambda arm, q, **kw: arm.jacobian(q, frame="tool", **kw),
    "hessian": lambda arm, q, **kw: arm.hessian(q, **kw),
    "state": lambda arm, q, **kw: arm.state(q, gradient=True, **kw),
    "manipulability": lambda arm, q, **kw: arm.manipulability(q, **kw),
    "manipulability_trans": lambda arm, q, **kw: arm.manipulability(q, axes="trans", **kw),
    "manipulability_gradient": lambda arm, q, **kw: arm.manipulability_gradient(q, **kw),
    "check": lambda arm, q, **kw: arm.check(q, **kw),
}
method = pytest.mark.parametrize("call", list(METHODS.values()), ids=list(METHODS))


def numbers_in(msg: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", msg)]


def mentions(msg: str, value: float, rel: float = 1e-5) -> bool:
    """Whether ``msg`` prints ``value`` (to 6 significant digits)."""
    return any(abs(x - value) <= rel * max(abs(value), 1e-12) for x in numbers_in(msg))


# ---- shape and value ---------------------------------------------------------------


@method
@pytest.mark.parametrize(
    "q",
    [np.zeros(6), np.zeros(8), np.float64(0.0), np.zeros((3, 6)), np.zeros((7, 3)), np.zeros(0)],
    ids=["6", "8", "scalar", "3x6", "7x3", "empty"],
)
def test_wrong_shape(left: br.Arm, call: Callable[..., Any], q: np.ndarray) -> None:
    with pytest.raises(br.InputError, match=r"shape \(\.\.\., 7\)"):
        call(left, q)


@method
def test_non_numeric(left: br.Arm, call: Callable[..., Any]) -> None:
    with pytest.raises(br.InputError):
        call(left, ["a", "b", "c", "d", "e", "f", "g"])
    with pytest.raises(br.InputError):
        call(left, [[0.0] * 7, [0.0] * 6])  # ragged


@method
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("check_limits", [True, False])
def test_non_finite(left: br.Arm, call: Callable[..., Any], bad: float, check_limits: bool) -> None:
    q = left.pose("neutral")
    q[3] = bad
    with pytest.raises(br.InputError, match="left_e1") as exc:
        call(left, q, check_limits=check_limits)
    assert not isinstance(exc.value, br.JointLimitError)
    assert "finite" in str(exc.value)
    Q = np.tile(left.pose("neutral"), (5, 1))
    Q[2, 5] = bad
    with pytest.raises(br.InputError, match=r"left_w1.*configuration 2 of the batch"):
        call(left, Q, check_limits=check_limits)


def test_non_finite_batch_reports_first_row(left: br.Arm) -> None:
    Q = np.zeros((3, 4, 7))
    Q[1, 2, 0] = np.nan  # flat index 6
    Q[2, 0, 0] = np.nan
    with pytest.raises(br.InputError, match=r"left_s0.*configuration 6 of the batch"):
        left.jacobian(Q)


def test_input_is_not_modified_and_shapes_kept(left: br.Arm) -> None:
    Q = np.random.default_rng(1).uniform(left.lower, left.upper, size=(2, 3, 7))
    Q0 = Q.copy()
    assert left.fk(Q).shape == (2, 3, 4, 4)
    assert left.frames(Q).shape == (2, 3, 8, 4, 4)
    assert left.jacobian(Q).shape == (2, 3, 6, 7)
    assert left.jacobian(Q, axes="rot").shape == (2, 3, 3, 7)
    assert left.hessian(Q).shape == (2, 3, 7, 6, 7)
    assert left.manipulability(Q).shape == (2, 3)
    assert left.manipulability_gradient(Q).shape == (2, 3, 7)
    np.testing.assert_array_equal(Q, Q0)
    # lists and integer arrays are accepted
    np.testing.assert_allclose(left.fk([0, 0, 0, 1, 0, 1, 0]), left.fk(np.array([0.0, 0, 0, 1, 0, 1, 0])))


# ---- names ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda a, q: a.fk(q, frame="tool"),  # poses exist in base and body only
        lambda a, q: a.fk(q, frame="world"),
        lambda a, q: a.frames(q, frame="tool"),
        lambda a, q: a.jacobian(q, frame="world"),
        lambda a, q: a.hessian(q, frame="Base"),
    ],
    ids=["fk-tool", "fk-world", "frames-tool", "jacobian-world", "hessian-Base"],
)
def test_unknown_frame(left: br.Arm, call: Callable[..., Any]) -> None:
    with pytest.raises(br.InputError, match="unknown frame"):
        call(left, left.pose("neutral"))


def test_unknown_axes(left: br.Arm) -> None:
    q = left.pose("neutral")
    with pytest.raises(br.InputError, match="unknown axes"):
        left.jacobian(q, axes="xyz")
    with pytest.raises(br.InputError, match="unknown axes"):
        left.manipulability(q, axes="linear")
    with pytest.raises(br.InputError, match="unknown axes"):
        br.manipulability(left.jacobian(q), axes="angular")


def test_unknown_arm_tool_pose() -> None:
    with pytest.raises(br.InputError, match="unknown arm 'middle'"):
        br.baxter.arm("middle")
    with pytest.raises(br.InputError, match="unknown arm"):
        br.baxter.arm("Left")
    with pytest.raises(br.InputError, match=r"unknown tool 'hammer'.*gripper"):
        br.baxter.arm("left", tool="hammer")
    with pytest.raises(br.InputError, match="unknown tool"):
        br.baxter.right_arm(tool="")
    with pytest.raises(br.InputError, match=r"unknown pose 'tucked'.*neutral"):
        br.baxter.left_arm().pose("tucked")


@pytest.mark.parametrize(
    "offset", [(0.0, 0.1), np.eye(3), np.full(3, np.nan), np.full((4, 4), np.inf), [[1, 2], [3, 4]]]
)
def test_bad_tool_offset(offset: Any) -> None:
    with pytest.raises(br.InputError, match="offset"):
        br.baxter.arm("left", offset=offset)


def test_bad_tool_transform(left: br.Arm) -> None:
    with pytest.raises(br.InputError, match="T_flange_tool"):
        left.with_tool(np.eye(3))


def test_poses_are_copies_and_within_limits(arm: br.Arm) -> None:
    for name in ("neutral", "thesis_start", "zeros"):
        q = arm.pose(name)
        q[:] = 99.0  # must not change the arm's pose
        assert np.all(arm.pose(name) != 99.0)
        arm.check(arm.pose(name))  # inside the limits


# ---- joint limits --------------------------------------------------------------------


@pytest.mark.parametrize("j", range(7))
@pytest.mark.parametrize("side_", ["above", "below"])
def test_out_of_limits_names_joint_value_and_limit(arm: br.Arm, j: int, side_: str) -> None:
    q = (arm.lower + arm.upper) / 2
    value = arm.upper[j] + 0.25 if side_ == "above" else arm.lower[j] - 0.25
    q[j] = value
    for call in METHODS.values():
        with pytest.raises(br.JointLimitError) as exc:
            call(arm, q)
        e = exc.value
        assert isinstance(e, br.InputError) and isinstance(e, br.BaxterRedundancyError)
        assert isinstance(e, ValueError)
        name = arm.joint_names[j]
        assert e.joint == name and e.value == value and e.index == 0
        assert e.lower == arm.lower[j] and e.upper == arm.upper[j]
        msg = str(e)
        assert name in msg
        assert mentions(msg, value)
        assert mentions(msg, arm.upper[j] if side_ == "above" else arm.lower[j])
        assert ("upper" if side_ == "above" else "lower") in msg
        assert "check_limits=False" in msg
        assert "batch" not in msg  # a single configuration


def test_limit_message_example(left: br.Arm) -> None:
    q = left.pose("neutral")
    q[3] = -0.3
    with pytest.raises(
        br.JointLimitError, match=r"left_e1 = -0\.3 rad is below the lower limit \[-0\.05, 2\.618\]"
    ):
        left.fk(q)


def test_limits_are_inclusive(arm: br.Arm) -> None:
    arm.fk(arm.lower)
    arm.fk(arm.upper)
    for j in range(7):
        q = arm.upper.copy()
        q[j] = np.nextafter(arm.upper[j], np.inf)
        with pytest.raises(br.JointLimitError):
            arm.fk(q)
        q = arm.lower.copy()
        q[j] = np.nextafter(arm.lower[j], -np.inf)
        with pytest.raises(br.JointLimitError):
            arm.fk(q)


@method
def test_check_limits_false_computes_anyway(arm: br.Arm, call: Callable[..., Any]) -> None:
    """Outside the limits, check_limits=False computes; by 2 pi periodicity the result equals
    the in-limit result (for every method but ``check``, which returns q itself)."""
    q = arm.pose("neutral")
    q_out = q.copy()
    q_out[[1, 3, 5]] += 2 * np.pi  # s1, e1, w1 beyond their upper limits
    with pytest.raises(br.JointLimitError):
        call(arm, q_out)
    got = call(arm, q_out, check_limits=False)
    ref = call(arm, q)
    if call is METHODS["check"]:
        np.testing.assert_array_equal(got, q_out)
        return
    for g, r in zip(
        got if isinstance(got, tuple) else (got,), ref if isinstance(ref, tuple) else (ref,), strict=True
    ):
        np.testing.assert_allclose(g, r, atol=1e-12, rtol=0)


def test_far_outside_limits_finite(left: br.Arm) -> None:
    Q = np.random.default_rng(3).uniform(-1e3, 1e3, size=(100, 7))
    for call in METHODS.values():
        out = call(left, Q, check_limits=False)
        for o in out if isinstance(out, tuple) else (out,):
            assert np.all(np.isfinite(o))


def test_batched_limit_error_names_batch_index(left: br.Arm) -> None:
    Q = np.tile(left.pose("neutral"), (6, 1))
    Q[4, 1] = 1.5  # s1 upper 1.047
    Q[5, 0] = 9.0
    with pytest.raises(br.JointLimitError) as exc:
        left.manipulability(Q)
    assert exc.value.index == 4 and exc.value.joint == "left_s1"
    assert "configuration 4 of the batch" in str(exc.value)
    Q3 = Q.reshape(2, 3, 7)
    with pytest.raises(br.JointLimitError, match="configuration 4 of the batch") as exc:
        left.jacobian(Q3)
    assert exc.value.index == 4


def test_batched_limit_error_names_batch_index_zero(left: br.Arm) -> None:
    """The first configuration of a batch is named too (index 0 is a batch index)."""
    Q = np.tile(left.pose("neutral"), (3, 1))
    Q[0, 3] = -1.0
    with pytest.raises(br.JointLimitError, match="configuration 0 of the batch") as exc:
        left.fk(Q)
    assert exc.value.index == 0


# ---- Jacobian functions ---------------------------------------------------------------


@pytest.mark.parametrize(
    "fn",
    [br.manipulability, br.singular_values, br.condition_number, br.min_singular_value, br.ellipsoid_axes],
)
def test_bad_jacobian(fn: Callable[..., Any]) -> None:
    with pytest.raises(br.InputError, match="shape"):
        fn(np.ones(7))
    with pytest.raises(br.InputError, match="m <= n"):
        fn(np.ones((7, 6)))  # more rows than columns
    with pytest.raises(br.InputError, match="m <= n"):
        fn(np.ones((0, 7)))
    J = np.ones((6, 7))
    J[2, 3] = np.nan
    with pytest.raises(br.InputError, match="NaN"):
        fn(J)
    J[2, 3] = np.inf
    with pytest.raises(br.InputError, match="NaN or infinite"):
        fn(J)


def test_bad_axes_selection_shape() -> None:
    with pytest.raises(br.InputError, match=r"\(\.\.\., 6, n\)"):
        br.manipulability(np.ones((5, 7)), axes="trans")


@pytest.mark.parametrize("m", [0, -1])
def test_ball_volume_bad_dimension(m: int) -> None:
    with pytest.raises(br.InputError):
        br.ball_volume(m)
