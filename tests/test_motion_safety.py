"""Motion safety of the closed loop: acceleration bound, no chatter, clamping at limits, dt, horizon."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import baxter_redundancy as br
from baxter_redundancy.control import Controller, JointLimits, Manipulability
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.loop import Line, run
from baxter_redundancy.sim import SimulatedBaxter

ARM = br.baxter.left_arm()
LO, UP, VMAX = np.asarray(ARM.lower), np.asarray(ARM.upper), np.asarray(ARM.velocity_limits)
DT = 0.01


def _start(kind: str) -> np.ndarray:
    q = ARM.pose("thesis_start").copy()
    if kind == "singular":  # stretched straight: J loses rank exactly
        q = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
    elif kind == "e1_upper":  # a generic posture (e0, w0 not 0) with e1 at its upper limit
        q = q + np.array([0.1, -0.05, 0.4, 0.0, 0.3, 0.1, -0.2])
        q[3] = UP[3]
    elif kind == "s1_lower":
        q[1] = LO[1]
    return q


def _run(q0, axis, frame, speed, duration, k1, method, objective, amax=None):
    ctl = Controller(ARM, objective, k1=k1, dt=DT, method=method, max_acceleration=amax)
    robot = SimulatedBaxter({"left": q0})
    res = run(robot, ctl, Line.along(ARM, q0, axis, frame, speed, duration))
    return res, ctl


@settings(max_examples=25, deadline=None)
@given(
    start=st.sampled_from(["thesis", "singular", "e1_upper", "s1_lower"]),
    axis=st.sampled_from(["x", "y", "z", "-z"]),
    frame=st.sampled_from(["base", "body"]),
    speed=st.sampled_from([0.05, 0.5]),  # 0.5 m/s for 1.5 s leaves the workspace
    k1=st.sampled_from([0.0, 20.0, 1e4, 1e6]),
    method=st.sampled_from(["pinv", "dls"]),
    objective=st.sampled_from(["manipulability", "limits"]),
)
def test_acceleration_speed_and_joint_limits_hold_over_random_runs(
    start, axis, frame, speed, k1, method, objective
) -> None:
    obj = Manipulability() if objective == "manipulability" else JointLimits()
    res, ctl = _run(_start(start), axis, frame, speed, 1.5, k1, method, obj)
    qd = res.qdot[:-1]  # the last sample is measured, not commanded
    dq = np.diff(np.vstack([np.zeros(7), qd]), axis=0)  # from rest
    assert np.all(np.abs(dq) <= ctl.max_acceleration * DT * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(qd) <= VMAX * (1 + 1e-12))
    assert np.all(res.q <= UP + 1e-12) and np.all(res.q >= LO - 1e-12)
    assert res.stats["rejected_commands"] == 0
    assert not [e for e in res.events if e.kind in ("rejected", "limit_clip")]


@pytest.mark.parametrize(
    ("q0", "axis", "speed", "k1", "method"),
    [
        (_start("thesis"), "y", 0.5, 20.0, "pinv"),  # the repro: leaves the workspace
        (_start("singular"), "x", 0.1, 0.0, "pinv"),  # singular start, plain pseudo-inverse
        (_start("thesis"), "y", 0.05, 1e6, "pinv"),  # huge k1
    ],
)
def test_no_full_speed_reversals_on_consecutive_steps(q0, axis, speed, k1, method) -> None:
    res, _ = _run(q0, axis, "body", speed, 6.0, k1, method, Manipulability())
    qd = res.qdot[:-1]
    fast = np.abs(qd) > 0.5 * VMAX
    flips = (np.sign(qd[1:]) != np.sign(qd[:-1])) & fast[1:] & fast[:-1]
    assert not flips.any()
    assert np.max(np.abs(np.diff(qd, axis=0)) / DT) <= 16.0 * (1 + 1e-9)  # old code: 400 rad/s^2


def test_default_acceleration_bound_is_full_speed_in_a_quarter_second() -> None:
    ctl = Controller(ARM, dt=DT)
    assert np.allclose(ctl.max_acceleration, VMAX / 0.25)
    assert np.allclose(Controller(ARM, dt=DT, max_acceleration=5.0).max_acceleration, 5.0)
    for bad in (0.0, -1.0, float("nan"), [1.0, 2.0]):
        with pytest.raises(ConfigError, match="max_acceleration"):
            Controller(ARM, dt=DT, max_acceleration=bad)


def test_joint_at_its_limit_is_clamped_and_the_others_carry_the_task() -> None:
    q0 = _start("e1_upper")
    res, _ = _run(q0, "z", "body", 0.05, 2.0, 5.0, "pinv", JointLimits())
    travelled = np.linalg.norm(res.T[-1, :3, 3] - res.T[0, :3, 3])
    assert travelled > 0.09  # the tool moved 0.1 m (old code: 0, frozen)
    # e1 stays clamped: the other six joints are weak along body z here (sigma_min 0.012)
    assert res.max_position_error < 1e-2
    assert np.all(res.q[:, 3] <= UP[3] + 1e-12)
    assert np.all(res.qdot[:, 3] <= 1e-12)  # never commanded towards the limit


def test_braking_keeps_a_fast_joint_off_its_limit() -> None:
    # command e1 at full speed towards its limit: the controller brakes in time
    ctl = Controller(ARM, None, dt=DT, kp=0, ko=0, task="position")
    q = ARM.pose("thesis_start").copy()
    q[3] = UP[3] - 0.2
    ctl.reset(np.r_[0, 0, 0, 2.0, 0, 0, 0])
    T = ARM.fk(q)
    from baxter_redundancy.control import pack_reference

    for _ in range(100):
        cmd = ctl.step(q, pack_reference(T[:3, 3], T[:3, :3], [0, 0, 0], [0, 0, 0]))
        q = q + cmd.qdot * DT
        assert q[3] <= UP[3]
    assert abs(ctl.previous_command[3]) < 1e-9 or q[3] < UP[3]


def test_dt_not_below_the_command_timeout_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"0\.2 s command timeout"):
        Controller(ARM, dt=0.25, kp=1.0, ko=1.0)
    robot = SimulatedBaxter()
    with pytest.raises(InputError, match=r"0\.2 s command timeout"):
        robot.step(0.2)


@pytest.mark.parametrize("h", [float("nan"), 0.0, -0.01, float("inf")])
def test_horizon_must_be_finite_and_positive(h: float) -> None:
    with pytest.raises(InputError, match="horizon"):
        SimulatedBaxter(horizon=h)
    robot = SimulatedBaxter()
    with pytest.raises(InputError, match="horizon"):
        robot.command_velocity("left", np.zeros(7), horizon=h)


def test_step_longer_than_the_horizon_records_a_limit_clip() -> None:
    q = ARM.pose("neutral").copy()
    q[3] = UP[3] - 0.001
    robot = SimulatedBaxter({"left": q})
    v = np.zeros(7)
    v[3] = 0.05
    assert robot.command_velocity("left", v, horizon=0.01)  # fine over 10 ms
    robot.step(0.1)  # ... but the step is 100 ms
    clip = [e for e in robot.events if e.kind == "limit_clip"]
    assert len(clip) == 1 and clip[0].joint == 3 and "left_e1" in clip[0].detail
    assert f"{UP[3]:.6g}" in clip[0].detail
    st_ = robot.joint_state("left")
    assert st_.position[3] == UP[3]
    assert st_.velocity[3] == pytest.approx(0.001 / 0.1)  # executed, not commanded


def test_joint_state_velocity_is_the_executed_one() -> None:
    robot = SimulatedBaxter()
    v = np.full(7, 0.1)
    assert robot.command_velocity("left", v)
    assert np.all(robot.joint_state("left").velocity == 0.0)  # nothing executed yet
    robot.step(0.01)
    assert np.array_equal(robot.joint_state("left").velocity, v)
    for _ in range(25):  # times out after 0.2 s
        robot.step(0.01)
    assert np.all(robot.joint_state("left").velocity == 0.0)
    assert np.array_equal(robot.commanded_velocity("left"), np.zeros(7))


def test_fast_path_gives_the_general_paths_command_on_random_states() -> None:
    """The shortcut past sns (the unclamped command fits every box) changes no bit of the result."""
    from baxter_redundancy.control import Posture, pack_reference
    from baxter_redundancy.control.resolvers import buffer as S

    rng = np.random.default_rng(8)
    fast_taken = 0
    for task, method, obj, k1 in [
        ("pose", "pinv", Manipulability(), 20.0),
        ("pose", "dls", JointLimits(), 1e4),
        ("position", "pinv", Posture(ARM.pose("thesis_start")), 5.0),
    ]:
        fast = Controller(ARM, obj, k1=k1, dt=DT, task=task, method=method)
        general = Controller(ARM, obj, k1=k1, dt=DT, task=task, method=method)
        general.resolver.params = general.resolver.params._replace(sns_always=True)
        free = Controller(ARM, obj, k1=k1, dt=DT, task=task, method=method, max_acceleration=np.inf)
        for i in range(120):
            q = LO + (UP - LO) * rng.uniform(0.0, 1.0, 7)
            if i % 4 == 1:  # one joint next to a limit
                j = rng.integers(7)
                q[j] = UP[j] - rng.uniform(0.0, 1e-3)
            T = ARM.fk(q)
            ref = pack_reference(
                T[:3, 3] + rng.normal(0.0, 0.003, 3),
                T[:3, :3],
                rng.normal(0.0, [0.02, 0.3, 1.0][i % 3], 3),
                rng.normal(0.0, 0.2, 3),
            )
            if i % 2:  # from the resolved command (the common case: no bound active)
                prev = free.step(q, ref).qdot * rng.choice([1.0, 1.0 - 1e-3])
            else:
                prev = rng.normal(0.0, 1.0, 7) * VMAX * rng.choice([0.0, 0.01, 0.3])
            a, b = np.empty(7 + S.N_DIAG), np.empty(7 + S.N_DIAG)
            for ctl, out in ((fast, a), (general, b)):
                ctl.reset(prev)
                ctl.step_into(q, ref, out)
            np.testing.assert_array_equal(a, b)
            fast_taken += a[7 + S.CLAMPED] == 0 and a[7 + S.SCALE] == 1.0
    assert 60 <= fast_taken <= 300, fast_taken  # both paths ran on many of the 360 states
