"""Torque mode (``JointCommand`` mode 3) on the MuJoCo Baxter, offline (no ROS): the drive's checks
(shape, finite, peak torques, speed), gravity compensation, the command timeout back to a position
hold, and the sim node's routing of mode 3 on both backends on a virtual clock."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="torque mode is simulated on the MuJoCo backend (extra 'mujoco')")

from baxter_redundancy.mujoco import MujocoBaxter
from baxter_redundancy.mujoco.torque import TorqueDrive
from baxter_redundancy.ros import SimNodeCore, msgs
from baxter_redundancy.sim import SimulatedBaxter

#: Rethink's default joint springs (baxter_examples cfg/JointSpringsExample.cfg, N m / rad) and a
#: damping (N m s / rad) of our own, heavier than its 0.1 default so that the arm settles in seconds.
SPRING = np.array([10.0, 15.0, 5.0, 5.0, 3.0, 2.0, 1.5])
DAMPING = np.array([2.0, 2.0, 1.0, 1.0, 0.3, 0.1, 0.05])


def _kinds(robot: MujocoBaxter, arm: str = "left") -> list[str]:
    return [e.kind for e in robot.events if e.arm == arm]


def test_zero_torque_floats_the_arm_and_a_spring_law_reaches_its_rest() -> None:
    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    q0 = robot.joint_state("left").position.copy()
    qr = robot.joint_state("right").position.copy()
    for _ in range(100):  # 1 s of zero torque: gravity compensated, the arm floats where it is
        assert drive.command("left", np.zeros(7))
        drive.step(0.01)
    assert np.abs(robot.joint_state("left").position - q0).max() < 1e-6
    rest = q0 + np.array([0.2, -0.1, 0.0, 0.2, 0.0, 0.1, 0.0])
    for _ in range(600):  # 6 s of a damped spring at 100 Hz
        s = robot.joint_state("left")
        drive.command("left", SPRING * (rest - s.position) - DAMPING * s.velocity)
        drive.step(0.01)
    err = np.abs(robot.joint_state("left").position - rest)
    # the spring's static error: the joint damping and the other joints' coupling; under 0.02 rad
    assert err.max() < 0.02, err
    assert np.abs(robot.joint_state("right").position - qr).max() < 1e-3  # the other arm held
    assert _kinds(robot) == ["torque_mode"] and drive.active("left") and not drive.active("right")


def test_checks_before_the_physics_and_the_timeout_back_to_position_hold() -> None:
    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    limits = robot.model("left").torque_limits
    big = np.array([0.0, 0.0, 0.0, 80.0, 0.0, 0.0, -20.0])
    for _ in range(5):  # renewed unchanged: one saturated event
        assert drive.command("left", big)
        np.testing.assert_array_equal(drive.torque("left"), np.clip(big, -limits, limits))
    sat = [e for e in robot.events if e.kind == "saturated"]
    assert len(sat) == 1 and "left_e1 80 -> 50 N m" in sat[0].detail and "left_w2 -20 -> -15" in sat[0].detail
    for bad in ([np.nan] * 7, [1.0, 2.0], [[0.0] * 7], "x"):
        assert not drive.command("left", bad)
        assert not drive.active("left") and np.all(drive.torque("left") == 0.0)
        assert robot.events[-1].kind == "rejected"
    # the timeout: no renewal for 0.2 s, then a position hold where the arm is
    drive.command("left", np.zeros(7))
    t0 = robot.time
    while drive.active("left"):
        drive.step(0.01)
    out = [e for e in robot.events if e.kind == "timeout" and "torque" in e.detail]
    assert len(out) == 1 and out[0].t - t0 == pytest.approx(drive.timeout, abs=0.011)
    q1 = robot.joint_state("left").position.copy()
    for _ in range(100):
        drive.step(0.01)
    assert np.abs(robot.joint_state("left").position - q1).max() < 1e-3  # held (the servos back on)


def test_a_joint_past_its_speed_limit_ends_torque_mode() -> None:
    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    tau = np.zeros(7)
    tau[6] = 15.0  # w2's peak torque on the light hand: past 4 rad/s within a fraction of a second
    for _ in range(200):
        if not drive.command("left", tau) or not drive.active("left"):
            break
        drive.step(0.01)
        if not drive.active("left"):
            break
    ev = [e for e in robot.events if e.kind == "speed_exceeded"]
    assert len(ev) == 1 and ev[0].joint == 6 and "left_w2" in ev[0].detail
    for _ in range(100):  # then held: the servos brake and hold
        drive.step(0.01)
    assert abs(robot.joint_state("left").velocity[6]) < 1e-2


def test_a_stiff_spring_law_never_runs_a_joint_past_its_speed_limit() -> None:
    """Three times the springs toward a rest 0.3-0.6 rad away, renewed every 10 ms for 3 s: e1 reaches
    its speed limit mid-motion. Checked after the physics step only, it was at 1.0068 of its limit at
    a physics step before torque mode ended; the drive's speed-dependent torque limit stops it at the
    limit (within 1e-9 of it), then ends torque mode (the command renewed enters it again)."""
    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    vmax = robot.model("left").velocity_limits
    dof = drive._get("left").dof
    seen = np.zeros(7)
    check = drive.check_speed

    def watch() -> None:  # the speeds after every physics step
        nonlocal seen
        seen = np.maximum(seen, np.abs(robot.mj_data.qvel[dof]) / vmax)
        check()

    drive.check_speed = watch  # type: ignore[method-assign]
    rest = robot.joint_state("left").position + np.array([0.4, -0.3, 0.3, 0.4, 0.5, 0.3, 0.6])
    for _ in range(300):
        s = robot.joint_state("left")
        drive.command("left", 3.0 * SPRING * (rest - s.position) - DAMPING * s.velocity)
        drive.step(0.01)
    ev = [e for e in robot.events if e.kind == "speed_exceeded"]
    assert ev and all(e.joint == 3 and "would reach" in e.detail for e in ev)
    assert seen.max() <= 1.0 and seen[3] > 0.99  # 1.0068 before


def _spin(core: SimNodeCore, t0: float, t1: float, command=None, every: float = 0.01) -> float:
    t = t0
    while t < t1 - 1e-9:
        if command is not None:
            core.receive(msgs.joint_command_topic("left"), command(core), t)
        t = round(t + every, 9)
        core.poll(t)
    return t


def test_node_torque_mode_on_mujoco_with_the_limbs_timeout() -> None:
    core = SimNodeCore(MujocoBaxter(), enabled=True)
    names = list(core.joints["left"])
    core.poll(0.0)
    q0 = core.backend.joint_state("left").position.copy()
    rest = q0 + np.array([0.15, 0.0, 0.0, 0.15, 0.0, 0.0, 0.0])

    def spring(c: SimNodeCore) -> dict:
        s = c.backend.joint_state("left")
        return {
            "mode": 3,
            "command": list(SPRING * (rest - s.position) - DAMPING * s.velocity),
            "names": names,
        }

    t = _spin(core, 0.0, 5.0, spring)
    assert np.abs(core.backend.joint_state("left").position - rest).max() < 0.02
    assert core.torque.active("left")
    # a subset: the joints named get their torque, the others keep theirs
    core.receive(msgs.joint_command_topic("left"), {"mode": 3, "command": [1.0], "names": ["left_w0"]}, t)
    assert core.arm["left"].torque[4] == 1.0 and core.arm["left"].torque[0] != 0.0
    # the limb's own timeout (1 s here) holds torque mode that long on the last command, then holds
    core.receive(msgs.timeout_topic("left"), {"data": 1.0}, t)
    core.receive(msgs.joint_command_topic("left"), {"mode": 3, "command": [0.0] * 7, "names": names}, t)
    t_cmd = core.backend.time
    t = _spin(core, t, t + 0.9)
    assert core.torque.active("left")
    t = _spin(core, t, t + 0.3)
    assert not core.torque.active("left")
    out = [e for e in core.events if e.kind == "timeout" and e.arm == "left" and "1 s" in e.detail]
    assert len(out) == 1 and out[0].t - t_cmd == pytest.approx(1.0, abs=0.011)
    q1 = core.backend.joint_state("left").position.copy()
    t = _spin(core, t, t + 1.0)
    assert np.abs(core.backend.joint_state("left").position - q1).max() < 1e-3
    # a velocity command after torque mode: the servos take over
    core.receive(msgs.joint_command_topic("left"), {"mode": 3, "command": [0.0] * 7, "names": names}, t)
    assert core.torque.active("left")
    core.receive(
        msgs.joint_command_topic("left"), {"mode": 2, "command": [0.1] + [0.0] * 6, "names": names}, t
    )
    assert not core.torque.active("left")


def test_node_refuses_torque_mode_once_per_arm_on_the_kinematic_backend() -> None:
    core = SimNodeCore(SimulatedBaxter(), enabled=True)
    assert core.torque is None
    core.poll(0.0)
    q0 = core.backend.joint_state("left").position.copy()
    for side in ("left", "right"):
        names = list(core.joints[side])
        for k in range(50):
            core.receive(
                msgs.joint_command_topic(side), {"mode": 3, "command": [5.0] * 7, "names": names}, k * 0.01
            )
    said = [e for e in core.events if "torque mode" in e.detail]
    assert [e.arm for e in said] == ["left", "right"] and all(e.kind == "ignored" for e in said)
    core.poll(1.0)
    assert np.abs(core.backend.joint_state("left").position - q0).max() < 1e-12  # held
