"""The sim node's robot emulation offline (no ROS): modes and the position servo, the e-stop state
machine, the gripper, the head, and the node's new topics on a virtual clock."""

from __future__ import annotations

import math

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.ros import SimNodeCore, emulation, msgs
from baxter_redundancy.ros.node import quaternion_xyzw
from baxter_redundancy.sim import SimulatedBaxter


def _arm_command() -> emulation.ArmCommand:
    a = br.baxter.left_arm()
    return emulation.ArmCommand(tuple(a.joint_names), a.velocity_limits, a.lower, a.upper)


def test_estop_state_machine() -> None:
    s = emulation.AssemblyStateMachine()
    assert not s.enabled and s.enable(True) and s.ready
    s.stop()
    assert s.stopped and not s.enabled and s.estop_source == emulation.ESTOP_SOURCE_BRAIN
    assert not s.enable(True) and not s.enabled  # stopped: reset first
    assert s.reset() and s.message() == {
        "ready": False,
        "enabled": False,
        "stopped": False,
        "error": False,
        "estop_button": 0,
        "estop_source": 0,
    }
    s.enable(True)
    s.press_button()
    assert not s.reset() and s.stopped  # the button held down: nothing to reset
    s.release_button()
    assert s.estop_button == emulation.ESTOP_BUTTON_RELEASED and s.reset() and not s.stopped


def test_servo_caps_speed_and_subsets_keep_their_commands() -> None:
    c = _arm_command()
    q = np.zeros(7)
    c.command(emulation.POSITION_MODE, ["left_s0", "left_w2"], [1.0, -1.0], q)
    np.testing.assert_array_equal(c.target, [1.0, 0, 0, 0, 0, 0, -1.0])
    v = c.servo_velocity(q)
    cap = emulation.DEFAULT_SPEED_RATIO * c.vmax
    assert v[0] == cap[0] and v[6] == -cap[6] and np.all(v[1:6] == 0.0)
    c.command(emulation.POSITION_MODE, ["left_e1"], [0.5], q)  # the others keep their targets
    assert c.target[0] == 1.0 and c.target[3] == 0.5
    assert c.set_speed_ratio(7.0) == 1.0 and c.set_speed_ratio(-1.0) == 0.0
    assert np.all(c.servo_velocity(q) == 0.0)  # ratio 0: no motion
    c.command(emulation.VELOCITY_MODE, ["left_s1"], [0.2], q)
    np.testing.assert_array_equal(c.velocity, [0, 0.2, 0, 0, 0, 0, 0])
    c.command(emulation.POSITION_MODE, ["left_s0"], [9.0], q)  # beyond the limit: clipped into it
    assert c.target[0] == c.upper[0] and np.all(c.target[1:] == 0.0)  # from velocity mode: the others hold
    for bad in (
        (["left_s0", "left_s0"], [0.1, 0.1]),
        (["x"], [0.1]),
        (["left_s0"], [math.nan]),
        (["left_s0"], []),
    ):
        with pytest.raises(emulation.CommandError):
            c.command(emulation.VELOCITY_MODE, *bad, q)
    with pytest.raises(emulation.CommandError):
        c.command(5, ["left_s0"], [0.1], q)  # no such mode
    c.command(emulation.TORQUE_MODE, ["left_s0"], [0.1], q)  # from another mode: the others get 0 N m
    c.command(emulation.TORQUE_MODE, ["left_w2"], [-0.5], q)  # in torque mode: the others keep theirs
    np.testing.assert_array_equal(c.torque, [0.1, 0, 0, 0, 0, 0, -0.5])
    c.hold(q)
    assert c.mode == emulation.POSITION_MODE and np.all(c.torque == 0.0)


def test_gripper_calibrates_moves_at_its_velocity_and_echoes_commands() -> None:
    g = emulation.ElectricGripper()
    g.command("go", '{"position": 10}', "me", 1)
    assert g.target == 100.0  # uncalibrated: ignored
    g.command("calibrate", "", "me", 2)
    assert g.state()["ready"] == 0
    for _ in range(60):
        g.command("calibrate", "", "me", 2)  # the SDK's re-sends of a blocking command do not restart it
        g.step(0.01)
    assert g.calibrated and g.state()["calibrated"] == 1 and g.position == 100.0
    g.command("configure", '{"velocity": 25.0, "bogus": 3}', "me", 3)
    assert g.parameters["velocity"] == 25.0 and "bogus" not in g.parameters
    g.command("go", '{"position": 0}', "me", 4)
    g.step(1.0)  # 25 %/s
    assert g.position == pytest.approx(75.0) and g.state()["moving"] == 1
    assert g.state()["command_sender"] == "me" and g.state()["command_sequence"] == 4
    g.step(10.0)
    assert g.position == 0.0 and g.state()["moving"] == 0


def test_head_pans_within_its_limits() -> None:
    h = emulation.HeadServo()
    h.command_pan(5.0, 0.5)
    assert h.target == emulation.HEAD_PAN_LIMITS[1]
    h.step(1.0)
    assert h.pan == pytest.approx(0.5 * emulation.HEAD_PAN_SPEED) and h.message()["isTurning"]
    h.nod()
    assert h.message()["isNodding"]
    h.step(10.0)
    assert h.pan == emulation.HEAD_PAN_LIMITS[1] and not h.message()["isNodding"]


def test_quaternion_of_random_rotations() -> None:
    from scipy.spatial.transform import Rotation

    for R in Rotation.random(50, random_state=3).as_matrix():
        x, y, z, w = quaternion_xyzw(R)
        np.testing.assert_allclose(Rotation.from_quat([x, y, z, w]).as_matrix(), R, atol=1e-12)
        assert w >= 0.0


def test_node_position_mode_torque_refusal_stop_and_rate() -> None:
    core = SimNodeCore(SimulatedBaxter(), enabled=True)
    names = list(core.joints["left"])
    q0 = core.backend.joint_state("left").position
    core.poll(0.0)
    core.receive(msgs.speed_ratio_topic("left"), {"data": 0.1}, 0.0)
    target = q0.copy()
    target[0] += 0.4
    core.receive(msgs.joint_command_topic("left"), {"mode": 1, "command": list(target), "names": names}, 0.0)
    t, vmax = 0.0, 0.0
    while t < 3.0:
        t = core.next_publish(t)
        core.poll(t)
        vmax = max(vmax, abs(core.backend.joint_state("left").velocity[0]))
    cap = 0.1 * core.arm["left"].vmax[0]
    assert vmax <= cap * (1 + 1e-12)
    np.testing.assert_allclose(core.backend.joint_state("left").position, target, atol=1e-6)
    # endpoint state: the FK in the body frame
    es = core.endpoint_state_message("left", {"secs": 0, "nsecs": 0})
    T = core.models["left"].fk(target, frame="body")
    p = es["pose"]["position"]
    np.testing.assert_allclose([p["x"], p["y"], p["z"]], T[:3, 3], atol=1e-6)
    # torque mode: one refusal however many messages
    n0 = len(core.events)
    for k in range(20):
        core.receive(
            msgs.joint_command_topic("left"),
            {"mode": 3, "command": [0.0] * 7, "names": names},
            3.0 + k * 0.01,
        )
    refusals = [e for e in core.events[n0:] if "torque" in e.detail]
    assert len(refusals) == 1
    # the software e-stop: held, refused until reset
    core.receive(msgs.SET_SUPER_STOP, {}, 3.5)
    assert core.robot_state_message()["stopped"] is True
    core.receive(msgs.SET_SUPER_ENABLE, {"data": True}, 3.5)
    assert core.robot_state_message()["enabled"] is False
    core.receive(msgs.SET_SUPER_RESET, {}, 3.5)
    core.receive(msgs.SET_SUPER_ENABLE, {"data": True}, 3.5)
    assert core.robot_state_message()["enabled"] is True
    # joint_state_publish_rate
    core.receive(msgs.JOINT_STATE_PUBLISH_RATE, {"data": 20}, 4.0)
    assert core.period == pytest.approx(0.05)
    topics = {topic for topic, _ in core.poll(10.0, force=True)}
    assert {
        msgs.endpoint_state_topic("right"),
        msgs.gripper_topic("left", "state"),
        msgs.HEAD_STATE,
    } <= topics
    assert (
        msgs.navigator_topic("torso_left") in topics and msgs.digital_io_topic("left_inner_light") in topics
    )


def test_move_to_start_uses_position_mode_within_the_speed() -> None:
    from baxter_redundancy.ros import BaxterROS, DryRunTransport

    arm = br.baxter.left_arm()
    core = SimNodeCore(SimulatedBaxter({"left": arm.pose("neutral")}), enabled=True)
    tr = DryRunTransport(core)
    start = arm.pose("thesis_start")
    speeds: list[float] = []
    with BaxterROS(tr, arms=("left",)) as robot:
        step = robot.step

        def watched(dt: float) -> None:
            step(dt)
            speeds.append(float(np.abs(core.backend.joint_state("left").velocity).max()))

        robot.step = watched  # type: ignore[method-assign]
        robot.move_to("left", start, speed=0.3)
        assert np.abs(robot.joint_state("left").position - start).max() <= 1e-3
    commands = [f for _, topic, _, f in tr.sent if topic == msgs.joint_command_topic("left")]
    ratios = [f["data"] for _, topic, _, f in tr.sent if topic == msgs.speed_ratio_topic("left")]
    assert {c["mode"] for c in commands[:-3]} == {msgs.POSITION_MODE}  # (the last three: the exit hold)
    assert ratios == [pytest.approx(0.3 / 4.0), 0.3]  # speed / the fastest joint limit, then the SDK default
    assert max(speeds) <= 0.3 + 1e-12


def test_analog_io_and_the_ik_service_offline() -> None:
    from baxter_redundancy.ros import ik_service

    core = SimNodeCore(SimulatedBaxter(), enabled=True)
    core.poll(0.0)
    core.receive(msgs.ANALOG_OUTPUT_COMMAND, {"name": "torso_fan", "value": 70}, 0.1)
    core.receive(msgs.ANALOG_OUTPUT_COMMAND, {"name": "left_hand_range", "value": 3}, 0.1)  # an input
    states = dict(core.poll(0.2, force=True))
    assert states[msgs.analog_io_topic("torso_fan")]["value"] == 70.0
    assert states[msgs.analog_io_topic("left_hand_range")]["value"] == 65535.0
    assert core.events[-1].kind == "ignored" and "not an analog output" in core.events[-1].detail
    arm = core.models["left"]
    q = arm.pose("neutral")
    T = arm.fk(q, frame="body")
    T[0, 3] -= 0.05
    x, y, z, w = quaternion_xyzw(T[:3, :3])
    pose = {"header": {"frame_id": "base"}, "pose": {"position": dict(zip("xyz", T[:3, 3], strict=True))}}
    pose["pose"]["orientation"] = {"x": x, "y": y, "z": z, "w": w}
    far = {"header": {"frame_id": "base"}, "pose": {"position": {"x": 5.0}, "orientation": {"w": 1.0}}}
    zero_quat = {"header": {"frame_id": "base"}, "pose": {"position": {}, "orientation": {}}}
    r = ik_service.solve_position_ik(arm, {"pose_stamp": [pose, far, zero_quat]}, q)
    assert r["isValid"] == [True, False, False] and list(r["result_type"]) == [ik_service.SEED_CURRENT, 0, 0]
    sol = np.array(r["joints"][0]["position"])
    np.testing.assert_allclose(arm.fk(sol, frame="body"), T, atol=1e-5)
    assert r["joints"][1] == {"name": [], "position": []}
    # the null-space seed alone, and the same answer twice (seeded restarts)
    a = ik_service.solve_position_ik(arm, {"pose_stamp": [pose], "seed_mode": ik_service.SEED_NS_MAP}, q)
    b = ik_service.solve_position_ik(arm, {"pose_stamp": [pose], "seed_mode": ik_service.SEED_NS_MAP}, q)
    assert list(a["result_type"]) == [ik_service.SEED_NS_MAP] and a == b
