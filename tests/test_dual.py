"""Both arms in one loop (loop.dual): independence, the relative task, input errors."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.errors import InputError
from baxter_redundancy.loop import ArmPlan, Circle, Line, Relative, run, run_arms
from baxter_redundancy.sim import SimulatedBaxter

LEFT, RIGHT = br.baxter.left_arm(), br.baxter.right_arm()
QL, QR = LEFT.pose("thesis_start"), RIGHT.pose("thesis_start")


def _robot() -> SimulatedBaxter:
    return SimulatedBaxter({"left": QL, "right": QR})


def test_two_independent_arms_give_what_each_gives_alone() -> None:
    """Without a coupling the two arms' runs are bit-identical to the single-arm loop's."""
    tl = Line.along(LEFT, QL, "y", speed=0.1, duration=1.5)
    tr = Line.along(RIGHT, QR, "z", speed=0.05, duration=1.0)
    both = run_arms(
        _robot(),
        [
            ArmPlan("left", Controller(LEFT, Manipulability(), k1=5.0, dt=0.01), tl),
            ArmPlan("right", Controller(RIGHT, dt=0.01), tr),
        ],
    )
    alone_l = run(SimulatedBaxter({"left": QL}), Controller(LEFT, Manipulability(), k1=5.0, dt=0.01), tl)
    alone_r = run(SimulatedBaxter({"right": QR}), Controller(RIGHT, dt=0.01), tr)
    np.testing.assert_array_equal(both["left"].q, alone_l.q)
    # the right arm's task is shorter: the same steps, then held at rest until the left arm stops
    np.testing.assert_array_equal(both["right"].q, alone_r.q)
    assert both["left"].stats["ok"] and both["right"].stats["ok"]
    assert both["right"].stats["max_position_error_m"] == alone_r.stats["max_position_error_m"]


@pytest.mark.parametrize("path", ["line", "circle"])
def test_relative_task_keeps_the_grasp(path: str) -> None:
    """Carrying a box: the hands' relative pose stays within 2 mm / 0.01 rad of the grasp."""
    if path == "line":
        lead = Line.along(LEFT, QL, "x", speed=0.08, duration=2.0)
    else:
        lead = Circle(LEFT.fk(QL), 0.06, normal=(1.0, 0.0, 0.0), speed=0.1, duration=2.0)
    carry = Relative.hold("left", LEFT, QL, RIGHT, QR, duration=2.0)
    res = run_arms(
        _robot(),
        [
            ArmPlan("left", Controller(LEFT, dt=0.01), lead),
            ArmPlan("right", Controller(RIGHT, dt=0.01), carry),
        ],
    )
    st = res["right"].stats
    assert st["max_relative_position_error_m"] < 2e-3
    assert st["max_relative_orientation_error_rad"] < 1e-2
    assert res["left"].stats["ok"] and st["ok"]
    # the box moved: the leader's hand went along its path
    p = res["left"].T[:, :3, 3]
    assert np.linalg.norm(p[-1] - p[0]) > 0.05 or np.ptp(p, axis=0).max() > 0.1


def test_relative_task_follows_the_leader_it_has_not_the_path() -> None:
    """A leader held back by its speed caps lags its path; the follower keeps the grasp anyway."""
    lead = Line.along(LEFT, QL, "y", speed=0.3, duration=1.0)
    slow = Controller(LEFT, dt=0.01, speed_limits=np.full(7, 0.15))
    carry = Relative.hold("left", LEFT, QL, RIGHT, QR, duration=1.0)
    res = run_arms(
        _robot(),
        [ArmPlan("left", slow, lead), ArmPlan("right", Controller(RIGHT, dt=0.01), carry)],
        position_tolerance=0.02,
    )
    assert res["left"].stats["max_position_error_m"] > 0.03  # the leader missed its path
    assert res["right"].stats["max_relative_position_error_m"] < 5e-3  # the grasp held


def test_relative_reference_matches_finite_differences() -> None:
    """The feed-forward twist is the time derivative of the reference pose along a motion."""
    carry = Relative.hold("left", LEFT, QL, RIGHT, QR, duration=1.0)
    rng = np.random.default_rng(3)
    qd = rng.normal(size=7) * 0.3
    h = 1e-6
    r0 = carry.reference(QL, qd)
    r1 = carry.reference(QL + h * qd, qd)
    np.testing.assert_allclose((r1[:3] - r0[:3]) / h, r0[12:15], atol=1e-5)
    R0, R1 = r0[3:12].reshape(3, 3), r1[3:12].reshape(3, 3)
    W = (R1 - R0) / h @ R0.T  # skew(omega)
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], r0[15:18], atol=1e-5)


def test_run_arms_input_errors() -> None:
    tl = Line.along(LEFT, QL, "y", speed=0.1, duration=0.5)
    with pytest.raises(InputError, match="at least one"):
        run_arms(_robot(), [])
    with pytest.raises(InputError, match="once"):
        run_arms(_robot(), [ArmPlan("left", Controller(LEFT), tl), ArmPlan("left", Controller(LEFT), tl)])
    with pytest.raises(InputError, match="same dt"):
        run_arms(
            _robot(),
            [
                ArmPlan("left", Controller(LEFT, dt=0.01), tl),
                ArmPlan(
                    "right", Controller(RIGHT, dt=0.02), Line.along(RIGHT, QR, "y", speed=0.1, duration=0.5)
                ),
            ],
        )
    with pytest.raises(InputError, match="not one of the robot's arms"):
        run_arms(_robot(), [ArmPlan("middle", Controller(RIGHT), tl)])
    carry = Relative.hold("left", LEFT, QL, RIGHT, QR, duration=0.5)
    with pytest.raises(InputError, match="leader"):
        run_arms(_robot(), [ArmPlan("right", Controller(RIGHT), carry)])
    with pytest.raises(InputError, match="rotation"):
        Relative("left", LEFT, RIGHT, np.diag([1.0, 1.0, -1.0, 1.0]), 1.0)
