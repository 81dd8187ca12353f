"""An adversarial review of the planner, the QP's fallback order, per-step status, torque mode, the sim
node's position servo, the certified extrema and the new CLI options: each test failed before its fix."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.ros import SimNodeCore, emulation, msgs
from baxter_redundancy.sim import SimulatedBaxter

ARM = br.baxter.left_arm()
NAMES = list(ARM.joint_names)


def _core() -> SimNodeCore:
    core = SimNodeCore(SimulatedBaxter({"left": ARM.pose("neutral")}), enabled=True)
    core.advance(0.0)
    return core


def _q(core: SimNodeCore) -> np.ndarray:
    return np.array(core.backend.joint_state("left").position)


def test_position_hold_after_a_fast_velocity_command_stops_the_arm() -> None:
    """Velocity mode at 50 rad/s on s0 (the backend caps it), then a position command holding where the
    arm is, at speed ratio 0.1: the servo started from the 50 rad/s command and braked at the small
    ratio's rate, so the arm ran 1.6 rad on into s0's limit. It must stop near where it was told to hold."""
    core = _core()
    v = np.zeros(7)
    v[0] = 50.0
    core.receive(msgs.joint_command_topic("left"), {"mode": 2, "command": list(v), "names": NAMES}, 0.0)
    core.advance(0.05)
    core.receive(msgs.speed_ratio_topic("left"), {"data": 0.1}, 0.05)
    hold = _q(core)
    core.receive(msgs.joint_command_topic("left"), {"mode": 1, "command": list(hold), "names": NAMES}, 0.05)
    for t in np.arange(0.1, 2.0, 0.05):
        core.advance(float(t))
    # from s0's cap (2 rad/s) a stop within SERVO_BRAKE s travels at most cap * SERVO_BRAKE / 2 ~ 0.06 rad
    assert abs(_q(core)[0] - hold[0]) < 0.1
    assert abs(float(core.arm["left"].servo[0])) <= ARM.velocity_limits[0]


def test_speed_ratio_zero_while_moving_stops_the_servo() -> None:
    """set_speed_ratio(0) while the servo moves s0 at full speed: the acceleration and braking rates
    (cap / SERVO_RAMP, cap / SERVO_BRAKE) became 0, so the servo kept its last output for ever and the
    arm drove on past its target into the joint limit. Ratio 0 must stop the arm."""
    core = _core()
    q0 = _q(core)
    target = q0.copy()
    target[0] += 1.0
    core.receive(msgs.speed_ratio_topic("left"), {"data": 1.0}, 0.0)
    core.receive(msgs.joint_command_topic("left"), {"mode": 1, "command": list(target), "names": NAMES}, 0.0)
    core.advance(0.2)
    core.receive(msgs.speed_ratio_topic("left"), {"data": 0.0}, 0.2)
    at = _q(core)
    for t in np.arange(0.25, 3.0, 0.05):
        core.advance(float(t))
    assert abs(float(core.arm["left"].servo[0])) < 1e-9
    assert abs(_q(core)[0] - at[0]) < 0.15  # braked from <= 2 rad/s within about SERVO_BRAKE s
    assert _q(core)[0] < target[0]


def test_servo_within_its_cap_is_unchanged() -> None:
    """The fix above leaves the servo as it was when its last output is within the cap: the same
    outputs, step by step, as the documented ramp (accelerate at cap / SERVO_RAMP)."""
    a = emulation.ArmCommand(tuple(NAMES), ARM.velocity_limits, ARM.lower, ARM.upper)
    q = np.zeros(7)
    a.command(emulation.POSITION_MODE, NAMES[:1], [1.0], q)
    cap = emulation.DEFAULT_SPEED_RATIO * ARM.velocity_limits[0]
    v1 = a.servo_velocity(q, 0.01)[0]
    v2 = a.servo_velocity(q, 0.01)[0]
    assert v1 == cap / emulation.SERVO_RAMP * 0.01
    assert v2 == v1 + cap / emulation.SERVO_RAMP * 0.01


def test_a_low_joint_state_rate_does_not_change_which_velocity_commands_are_taken() -> None:
    """``sim-node --rate 0.5``: the limit look-ahead of an incoming velocity command was one state
    period (2 s), so 1.5 rad/s on s0 from the neutral pose (1.7 rad from its limit) was rejected, while
    at 100 Hz it moves the arm. The look-ahead is the backend's step, whatever the publish rate."""
    moved = {}
    for rate in (100.0, 0.5):
        core = SimNodeCore(SimulatedBaxter({"left": ARM.pose("neutral")}), rate=rate, enabled=True)
        core.advance(0.0)
        v = np.zeros(7)
        v[0] = 1.5
        core.receive(msgs.joint_command_topic("left"), {"mode": 2, "command": list(v), "names": NAMES}, 0.0)
        core.advance(0.1)
        moved[rate] = float(_q(core)[0] - ARM.pose("neutral")[0])
        assert not [e for e in core.events if e.kind == "rejected"], rate
    assert moved[0.5] == moved[100.0] and moved[100.0] > 0.1


def _full_torque_run() -> tuple[list, float]:
    """Peak torque on every joint of the MuJoCo Baxter's left arm, renewed every 10 ms for 0.5 s:
    the speed_exceeded events and the largest joint speed seen at a physics step, over its limit."""
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    tau = np.array([50.0, 50.0, 50.0, 50.0, 15.0, 15.0, 15.0])
    seen = 0.0
    dof = drive._get("left").dof
    step = drive.check_speed

    def watch() -> None:  # the speed at every check, before the check acts on it
        nonlocal seen
        seen = max(seen, float(np.max(np.abs(robot.mj_data.qvel[dof]) / ARM.velocity_limits)))
        step()

    drive.check_speed = watch  # type: ignore[method-assign]
    for k in range(50):
        if k == 0 or drive.active("left"):
            drive.command("left", tau)
        drive.step(0.01)
    return [e for e in robot.events if e.kind == "speed_exceeded"], seen


def test_torque_mode_checks_the_speed_at_every_physics_step() -> None:
    """Peak torque from rest: the speed check ran after each 10 ms robot step, so w2 was at 21.2 rad/s
    (5.3 times its 4 rad/s limit) when torque mode ended. Checked at every physics step (1 ms) it
    ended one physics step after the limit was passed: at 11.8 rad/s (see the next test)."""
    exceeded, seen = _full_torque_run()
    assert len(exceeded) == 1 and exceeded[0].joint == 6
    assert seen < 4.0  # 21.2 / 4 = 5.3 before; 11.79 / 4 = 2.95 checked every 1 ms; 1.0 limited


def test_torque_mode_never_runs_a_joint_far_past_its_speed_limit() -> None:
    """15 N m on w2 from rest passed its 4 rad/s limit within one 1 ms physics step (11.79 rad/s):
    a check after the step cannot help. The drive now predicts each joint's speed after the step
    (the implicit integrator's (M + h D) dv = h f) and limits the torque of a joint that would pass
    its limit to the one that takes it to the limit; then torque mode ends, as before. w2 stops at
    its limit (4 rad/s, to 1e-9 of it), the event naming the 11.79 rad/s the command would have
    given."""
    exceeded, seen = _full_torque_run()
    assert 0.99 < seen <= 1.0  # 2.95 before: the torque limited, not cut off
    assert len(exceeded) == 1 and exceeded[0].joint == 6 and "would reach 11.79 rad/s" in exceeded[0].detail


def _scene3_plan(**kw: object):  # type: ignore[no-untyped-def]
    from baxter_redundancy.experiments import avoidance as A
    from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere
    from baxter_redundancy.planning import plan_path

    s = A.generate_scene(3, seed=1, arm=ARM)
    scene = Scene([Obstacle(f"s{j}", Sphere(c, float(R))) for j, (c, R) in enumerate(zip(s.centers, s.radii, strict=True))])  # fmt: skip
    model = ProximityModel(ARM, scene, influence=A.INFLUENCE)
    return plan_path(ARM, s.trajectory(ARM), s.q0, model, samples=8, rate=100.0, speed_fraction=1.0, **kw)


def test_a_feasible_plan_never_exceeds_the_speed_caps() -> None:
    """``speed_fraction = 1.0`` (allowed: (0, 1]) on benchmark scene 3 (seed 1), 8 samples at 100 Hz:
    a feasible plan whose steps used 101 % of a joint's speed cap (``Plan.speed_ratio`` 1.0104,
    documented as <= 1: within caps): the re-projection onto each instant's pose moved postures past
    what the DP checked. The planner now searches again within 0.99 / 1.0104 of the caps and finds a
    plan within them (0.9903); the options it reports are the ones asked for. (The DP's own plan, as
    before the smoothing and the start from rest of issue 20's tracking change: the smoothed plan
    stays within the caps here without a repair, 0.88.)"""
    smoothed = _scene3_plan()
    assert smoothed.feasible and smoothed.speed_ratio <= 1.0
    plan = _scene3_plan(smooth=False, start_at_rest=False)
    assert plan.feasible and plan.speed_ratio <= 1.0
    assert plan.speed_ratio > 0.98  # (0.9903: the repaired search used 0.98 of the caps)
    assert plan.options.speed_fraction == 1.0
    dt = 1.0 / plan.options.rate
    assert np.all(np.abs(np.diff(plan.q_samples, axis=0)) <= ARM.velocity_limits * dt)
    assert plan.position_error.max() <= 10 * plan.options.tol


def test_a_plan_still_past_the_caps_after_the_repairs_is_infeasible(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a repair (REPAIRS = 0) the plan above passes a cap, and is answered Infeasible
    ("unreachable", at the first step past a cap), not returned as feasible."""
    from baxter_redundancy.planning import planner

    monkeypatch.setattr(planner, "REPAIRS", 0)
    v = _scene3_plan(smooth=False, start_at_rest=False)
    assert not v.feasible and v.reason == "unreachable"
    assert (
        "speed ratio 1.0104 > 1" in v.message and 0 < v.index < 200 and v.t == pytest.approx(v.index / 100.0)
    )


@pytest.mark.parametrize("kw", [{"abs_tol": -1.0}, {"abs_tol": float("nan")}, {"abs_tol": float("inf")},
                                {"max_boxes": 0}, {"max_boxes": 2.5}])  # fmt: skip
def test_certify_refuses_a_tolerance_or_budget_that_is_not_one(kw: dict) -> None:
    """``certify_max(arm, abs_tol=-1.0)`` squared the tolerance and returned Baxter's max certified to
    [0.140135, 0.142043] (1.4 % wide, while rel_tol asked 1e-6) as converged; max_boxes 0 ran the whole
    set-up and said 'did not reach rel_tol within 0 boxes'. Both are refused at once, by name."""
    from baxter_redundancy.analysis.certify import certify_max, certify_min
    from baxter_redundancy.errors import InputError

    name = next(iter(kw))
    with pytest.raises(InputError, match=name):
        certify_max(ARM, **kw)
    with pytest.raises(InputError, match=name):
        certify_min(ARM, **kw)


def test_certified_joint_map_refuses_a_joint_that_is_not_an_index() -> None:
    """``certified_joint_map(arm, 1.5, ...)`` passed the range check and raised numpy's IndexError."""
    from baxter_redundancy.analysis.certify import certified_joint_map
    from baxter_redundancy.errors import InputError

    for joint in (1.5, True, -1, 7):
        with pytest.raises(InputError, match="joint must be an integer"):
            certified_joint_map(ARM, joint, [0.0])  # type: ignore[arg-type]


def test_a_joint_state_that_is_not_finite_is_not_taken_as_the_robots_state() -> None:
    """A /robot/joint_states message with a NaN angle was stored as the arm's fresh state, and the limit
    look-ahead of the next command compared NaN (always False): a command toward the limits was taken.
    Such a message is not a state: the last finite one stays (and goes stale if nothing better comes)."""
    from baxter_redundancy.ros import BaxterROS, DryRunTransport

    core = SimNodeCore(SimulatedBaxter({"left": ARM.pose("neutral")}), enabled=True)
    with BaxterROS(DryRunTransport(core), arms=("left",)) as robot:
        before = robot.joint_state("left").position
        pos = np.zeros(len(core.names))
        pos[core.names.index("left_s0")] = np.nan
        robot._on_joint_states(
            {"name": list(core.names), "position": list(pos), "velocity": [0.0] * len(pos)}
        )
        assert np.array_equal(robot.joint_state("left").position, before)
        robot._on_joint_states({"name": list(core.names), "position": [0.0] * len(pos),
                                "velocity": [np.inf] * len(pos)})  # fmt: skip
        assert np.isfinite(robot.joint_state("left").velocity).all()
