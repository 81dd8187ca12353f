"""Rethink's own SDK (``baxter_interface`` 1.2.0) against ``baxter-redundancy sim-node`` (issue 21).

A roscore on a free port of 127.0.0.1 and one sim node (started here, ended here); the
``baxter_core_msgs`` Python package generated with genpy from the ``.msg``/``.srv`` files the
repository carries (:func:`baxter_redundancy.ros.msgs.write_python_package`); Rethink's
``baxter_interface`` and ``baxter_dataflow`` from the reference material beside the checkout (an
optional cross-check: skipped with the reason where absent), copied to a temporary folder with the
Python 2 -> 3 syntax fixes of :data:`SYNTAX_FIXES`, and nothing else changed. Each SDK client runs
in its own Python process (rospy's node is global to a process) whose PYTHONPATH has the copies, the
generated messages and Debian's folder of rospy; it prints one ``RESULT <json>`` line.

The tests run in file order on one node (the first measures the joint states around the node's
first command, so it must see a fresh node).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import reference_dir
from tests.test_ros import REASON, _end, _node, _wait

import baxter_redundancy as br
from baxter_redundancy.ros import emulation, msgs
from baxter_redundancy.ros._debian import DEBIAN_PACKAGES, RosUnavailableError, dist_packages

pytestmark = [
    pytest.mark.skipif(
        REASON is not None, reason=f"ROS 1 absent: {REASON}; install {' '.join(DEBIAN_PACKAGES)}"
    ),
    pytest.mark.integration,
]

SDK_SRC = reference_dir() / "baxter_interface" / "src"
EXAMPLES = reference_dir() / "baxter_examples" / "scripts"
JTA = "joint_trajectory_action/joint_trajectory_action.py"
#: The Python 2 -> 3 syntax fixes applied to the copies at test time (file, Python 2 text, Python 3 text);
#: each must match exactly once. Nothing else in Rethink's files is changed.
SYNTAX_FIXES = (
    ("baxter_interface/robot_enable.py", "except OSError, e:", "except OSError as e:"),  # line 167
    ("joint_velocity_wobbler.py", "for _ in xrange(100):", "for _ in range(100):"),  # line 72
    # line 61: the rate is published as std_msgs/UInt16; Python 2's struct packed the float 500.0 into
    # an unsigned short, Python 3's refuses a float (genpy: "field data must be unsigned integer type")
    ("joint_velocity_wobbler.py", "self._rate = 500.0  # Hz", "self._rate = 500  # Hz"),
    # ik_service_client.py lines 98, 116-118: Python 2's except and print statements
    (
        "ik_service_client.py",
        "except (rospy.ServiceException, rospy.ROSException), e:",
        "except (rospy.ServiceException, rospy.ROSException) as e:",
    ),
    (
        "ik_service_client.py",
        'print "\\nIK Joint Solution:\\n", limb_joints',
        'print("\\nIK Joint Solution:\\n", limb_joints)',
    ),
    ("ik_service_client.py", 'print "------------------"', 'print("------------------")'),
    ("ik_service_client.py", 'print "Response Message:\\n", resp', 'print("Response Message:\\n", resp)'),
    # Rethink's joint trajectory action server: Python 2's xrange, and map / zip that returned lists
    (JTA, "for jnt in xrange(num_joints):", "for jnt in range(num_joints):"),
    (
        JTA,
        "error = map(operator.sub, set_point, current)",
        "error = list(map(operator.sub, set_point, current))",
    ),
    (JTA, "return zip(joint_names, error)", "return list(zip(joint_names, error))"),
    (
        JTA,
        "self._fdbk.error.positions = map(operator.sub,\n"
        "                                         self._fdbk.desired.positions,\n"
        "                                         self._fdbk.actual.positions\n"
        "                                        )",
        "self._fdbk.error.positions = list(map(operator.sub,\n"
        "                                         self._fdbk.desired.positions,\n"
        "                                         self._fdbk.actual.positions\n"
        "                                        ))",
    ),
)
#: Files whose tabs are expanded to Python 2's 8 columns (lines 212-227 of the server mix tabs and spaces).
TAB_FIXES = (JTA,)
#: The MD5 sums of baxter_core_msgs 1.2.0 (genmsg's, over Rethink's .msg files) the robot's messages carry.
MD5 = {
    "AnalogIOState": "39af371963dc9e4447e91f430c720b33",
    "AnalogOutputCommand": "a7b945129a083ca4095d48aa94841d85",
    "AssemblyState": "356d9dd237ce73b2667da9235f541933",
    "CameraControl": "01e38dd67dfb36af457f0915248629d1",
    "CameraSettings": "d133bef4a3bd9a6e490a5dc91d20f429",
    "DigitalIOState": "29d0be3859dae81a66b28f167ecec98c",
    "DigitalOutputCommand": "23f05028c1a699fb83e22401228c3a9e",
    "EndEffectorCommand": "c003234e90416f2ca02ac7837c42cbb7",
    "EndEffectorProperties": "21b83773ab9a35216d11e427573c76cc",
    "EndEffectorState": "ade777f069d738595bc19e246b8ec7a0",
    "EndpointState": "44bea01d596ff699fa1447bec34167ac",
    "HeadPanCommand": "23b8a3f4b7ee9de7099d029e57660a8c",
    "HeadState": "71c43b264307205358e7e49be5601348",
    "JointCommand": "19bfec8434dd568ab3c633d187c36f2e",
    "NavigatorState": "680d121a1f16a32647298b292492fffd",
    "RobustControllerStatus": "2f15441b7285d915e7e59d3618e173f2",
}
#: How still "at rest" is (rad/s, m/s): exact on the kinematic backend; MuJoCo's servos hold against gravity.
REST = {"kinematic": 1e-9, "mujoco": 1e-3}
#: How far a measured joint speed may exceed the position-mode cap: none on either backend. (The
#: MuJoCo arm's servo overshoots a velocity step: 9-19 % of a 0.2 rad/s cap on s0 before the
#: position servo ramped its speed (emulation.SERVO_RAMP) and kept the backend's servo margin free;
#: now the largest measured is about 0.97 of the cap.)
OVERSHOOT = {"kinematic": 1e-9, "mujoco": 0.0}
STEADY = {"kinematic": 1e-9, "mujoco": 0.05}  # the same on a steady velocity command
HANG = 300.0  # s: hang guard of a client process (not a bound of any test)


def _apply_fixes(folder: Path) -> None:
    for rel in TAB_FIXES:
        p = folder / rel
        if p.exists():
            p.write_text(p.read_text(encoding="utf-8").expandtabs(8), encoding="utf-8")
    for rel, old, new in SYNTAX_FIXES:
        p = folder / rel
        if not p.exists():
            continue
        text = p.read_text(encoding="utf-8")
        assert text.count(old) == 1, f"{rel}: the fix {old!r} does not match once"
        p.write_text(text.replace(old, new), encoding="utf-8")


@pytest.fixture(scope="module")
def sdk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with Rethink's SDK (syntax-fixed copies), its examples and the generated messages."""
    if not (SDK_SRC / "baxter_interface" / "limb.py").exists():
        pytest.skip(
            f"optional cross-check: Rethink's baxter_interface is absent at {SDK_SRC} (the reference "
            "material beside the checkout, or $BAXTER_REFERENCE_DIR)"
        )
    out = tmp_path_factory.mktemp("sdk")
    for pkg in ("baxter_interface", "baxter_dataflow", "baxter_control", "joint_trajectory_action"):
        if (SDK_SRC / pkg).exists():
            shutil.copytree(SDK_SRC / pkg, out / pkg)
    scripts = ("joint_velocity_wobbler.py", "joint_position_waypoints.py", "ik_service_client.py")
    for script in (*scripts, "joint_trajectory_client.py"):
        if (EXAMPLES / script).exists():
            shutil.copy(EXAMPLES / script, out / script)
    _apply_fixes(out)
    msgs.write_python_package(out)
    try:  # the joint trajectory action's messages (needs Debian's trajectory_msgs and actionlib_msgs)
        msgs.write_control_msgs_package(out)
    except RosUnavailableError as exc:
        (out / "control_msgs.missing").write_text(str(exc), encoding="utf-8")
    return out


class Sim:
    """The sim node (a subprocess) and a subscriber on its joint states (arrival times and messages)."""

    def __init__(self, env: dict, uri: str, backend: str) -> None:
        from baxter_redundancy.ros import RospyTransport

        self.env, self.uri, self.backend = env, uri, backend
        self.proc = _node(env, "--ros-master-uri", uri, "--disabled", "--backend", backend)
        self.lock = threading.Lock()
        self.js: list[tuple[float, dict]] = []
        self.tr = RospyTransport()
        self.tr.subscribe(msgs.JOINT_STATES, msgs.TYPES["joint_states"], self._cb)
        try:
            _wait(  # (a cold kernel cache: the node compiles every kernel first, IK's too)
                lambda: bool(self.js) or self.proc.poll() is not None, HANG, "the node's first joint state"
            )
        except AssertionError as exc:  # end the node: a node left serving would block the next fixture
            self.tr.close()
            raise AssertionError(f"{exc}\n{_end(self.proc)[-3000:]}") from None
        assert self.proc.poll() is None, _end(self.proc)

    def _cb(self, m: dict) -> None:
        with self.lock:
            self.js.append((time.monotonic(), m))

    def q(self, side: str) -> np.ndarray:
        with self.lock:
            m = self.js[-1][1]
        names = br.baxter.arm(side).joint_names
        return np.array([m["position"][m["name"].index(n)] for n in names])


@pytest.fixture(scope="module", params=["kinematic", "mujoco"])
def sim(master, request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    if request.param == "mujoco":
        pytest.importorskip("mujoco", reason="the MuJoCo backend needs the mujoco package (extra 'mujoco')")
    uri, env = master
    # a cold kernel cache for the node: what a first start on a new machine compiles, and where
    cache = tmp_path_factory.mktemp(f"numba_cache_{request.param}")
    s = Sim({**env, "NUMBA_CACHE_DIR": str(cache)}, uri, request.param)
    yield s
    s.tr.close()
    out = _end(s.proc)
    print(out[-3000:])


PRELUDE = """
import json, sys, time
import rospy
import baxter_interface
from baxter_interface import CHECK_VERSION
rospy.init_node("sdk_client", anonymous=True, disable_signals=True)
def result(**kw):
    print("RESULT " + json.dumps(kw))
    sys.stdout.flush()
"""


def _client_env(sim: Sim, sdk: Path) -> dict:
    return {**sim.env, "PYTHONPATH": os.pathsep.join([str(sdk), dist_packages()]), "PYTHONUNBUFFERED": "1"}


def run_client(sim: Sim, sdk: Path, code: str) -> dict:
    """Run ``code`` (after :data:`PRELUDE`) in a Python process; its ``RESULT`` dict."""
    script = sdk / f"client_{time.monotonic_ns()}.py"
    script.write_text(PRELUDE + textwrap.dedent(code), encoding="utf-8")
    p = subprocess.run(
        [sys.executable, str(script)],
        env=_client_env(sim, sdk),
        capture_output=True,
        text=True,
        timeout=HANG,
        cwd=sdk,
    )
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    assert p.returncode == 0 and lines, f"exit {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return json.loads(lines[-1][len("RESULT ") :])


# ---- messages ------------------------------------------------------------------------------------
def test_every_carried_message_has_rethinks_md5() -> None:
    for name in msgs.BAXTER_MSGS:
        assert msgs.baxter_msg(name)._md5sum == MD5[name], name
    ref = reference_dir() / "baxter_common" / "baxter_core_msgs" / "msg"
    if ref.exists():  # optional cross-check: the carried files are Rethink's, byte for byte
        for name in msgs.BAXTER_MSGS:
            assert msgs.msg_text(name) == (ref / f"{name}.msg").read_text(encoding="utf-8"), name


# ---- the node's start: every kernel warm before the first message -----------------------------------
def test_first_command_does_not_stall_the_joint_states(sim: Sim) -> None:
    """No joint-state gap from the node's first message on (its start with a cold kernel cache and its
    first velocity and position commands) beyond a bound derived from the measured publish period."""
    from baxter_redundancy.ros import RospyTransport

    tr = RospyTransport()
    enable = tr.advertise(msgs.SET_SUPER_ENABLE, msgs.TYPES["bool"])
    pubs = {s: tr.advertise(msgs.joint_command_topic(s), msgs.TYPES["command"]) for s in ("left", "right")}
    time.sleep(2.0)  # connections made; joint states gathered before any command
    t_cmd = time.monotonic()
    enable({"data": True})
    for k in range(100):
        for s, pub in pubs.items():
            names = list(br.baxter.arm(s).joint_names)
            mode = 2 if k < 50 else 1  # velocity, then position (the servo's first use)
            cmd = [0.05] * 7 if mode == 2 else list(sim.q(s))
            pub({"mode": mode, "command": cmd, "names": names})
        time.sleep(0.01)
    time.sleep(1.0)
    tr.close()
    with sim.lock:
        t = np.array([_stamp(m) for _, m in sim.js])  # when the node published (its own stall shows)
    gaps = np.diff(t)  # from the node's first message on
    t0 = t_cmd - time.monotonic() + time.time()  # the first command, on the stamps' clock
    period = float(np.median(gaps))
    # a loaded host spreads the gaps: the bound is 10 periods, or 3x the 99th percentile measured
    bound = max(10 * period, 3 * float(np.percentile(gaps, 99)))
    after = gaps[t[1:] >= t0]
    warnings.warn(
        f"{sim.backend}: joint-state gaps: median period {period * 1e3:.1f} ms, p99 "
        f"{np.percentile(gaps, 99) * 1e3:.1f} ms, largest from the first message {gaps.max() * 1e3:.1f} ms, "
        f"after the first command {after.max() * 1e3:.1f} ms (bound {bound * 1e3:.0f} ms)",
        stacklevel=1,
    )
    assert gaps.max() <= bound


# ---- RobotEnable --------------------------------------------------------------------------------------
def test_robot_enable_disable_stop_reset(sim: Sim, sdk: Path) -> None:
    r = run_client(
        sim,
        sdk,
        """
        rs = baxter_interface.RobotEnable(versioned=True)  # checks rethink/software_version
        out = {"version": rospy.get_param("rethink/software_version")}
        rs.enable(); out["enabled"] = rs.state().enabled
        rs.disable(); out["disabled"] = not rs.state().enabled
        rs.enable()
        rs.stop(); s = rs.state()
        out["stopped"] = [s.stopped, s.enabled, s.estop_button, s.estop_source]
        rs.enable()  # stopped: the SDK resets, then enables
        out["re_enabled"] = rs.state().enabled
        rs.reset(); s = rs.state()
        out["reset"] = [s.enabled, s.stopped, s.error, s.estop_button, s.estop_source]
        rs.enable()
        result(**out)
        """,
    )
    assert r["version"] == emulation.SDK_VERSION == "1.2.0"
    assert r["enabled"] and r["disabled"] and r["re_enabled"]
    assert r["stopped"] == [True, False, 0, emulation.ESTOP_SOURCE_BRAIN]
    assert r["reset"] == [False, False, False, 0, 0]


# ---- Limb ----------------------------------------------------------------------------------------------
def test_limb_state_and_endpoint_pose_equal_our_fk(sim: Sim, sdk: Path) -> None:
    r = run_client(
        sim,
        sdk,
        """
        baxter_interface.RobotEnable().enable()
        out = {}
        for side in ("left", "right"):
            limb = baxter_interface.Limb(side)
            limb.exit_control_mode()
            rospy.sleep(0.5)
            p = limb.endpoint_pose()
            out[side] = {
                "names": limb.joint_names(),
                "q": [limb.joint_angles()[n] for n in limb.joint_names()],
                "qd": [limb.joint_velocities()[n] for n in limb.joint_names()],
                "effort": [limb.joint_efforts()[n] for n in limb.joint_names()],
                "position": list(p["position"]),
                "orientation": list(p["orientation"]),
                "twist": list(limb.endpoint_velocity()["linear"]) + list(limb.endpoint_velocity()["angular"]),
                "wrench": list(limb.endpoint_effort()["force"]) + list(limb.endpoint_effort()["torque"]),
            }
        result(**out)
        """,
    )
    from scipy.spatial.transform import Rotation

    for side in ("left", "right"):
        d = r[side]
        arm = br.baxter.arm(side, "electric_gripper")  # sim-node's default tool
        assert d["names"] == list(arm.joint_names)
        T = arm.fk(np.array(d["q"]), frame="body")  # Baxter's base frame (the URDF's `base` = torso)
        np.testing.assert_allclose(d["position"], T[:3, 3], atol=1e-6)
        R = Rotation.from_quat(d["orientation"]).as_matrix()  # (x, y, z, w), ROS's order
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-6)
        rest = REST[sim.backend]
        assert np.abs(d["qd"]).max() < rest and np.abs(d["twist"]).max() < rest  # at rest
        assert d["effort"] == [0.0] * 7 and d["wrench"] == [0.0] * 6


# ---- position mode --------------------------------------------------------------------------------------
def test_move_to_joint_positions_within_baxters_speed(sim: Sim, sdk: Path) -> None:
    ratio, d = 0.1, 0.6  # s0 by 0.6 rad at 10 % of its 2 rad/s: the speed cap sets the time
    r = run_client(
        sim,
        sdk,
        f"""
        baxter_interface.RobotEnable().enable()
        limb = baxter_interface.Limb("left")
        limb.set_joint_position_speed({ratio})
        rospy.sleep(0.5)
        q0 = limb.joint_angles()
        target = dict(q0); target["left_s0"] = q0["left_s0"] + {d}
        vmax = [0.0]; calls = [0]
        def watch():
            calls[0] += 1
            vmax[0] = max(vmax[0], max(abs(v) for v in limb.joint_velocities().values()))
            return False
        t0 = time.time()
        limb.move_to_joint_positions(target, timeout=60.0, test=watch)
        elapsed = time.time() - t0
        q1 = limb.joint_angles()
        # set_joint_positions once: the robot goes there (position mode has no timeout)
        back = dict(q0)
        limb.set_joint_position_speed(0.3)
        limb.set_joint_positions(back)
        rospy.sleep(4.0)
        q2 = limb.joint_angles()
        # raw position mode, a subset of the joints: the others keep their targets
        limb.set_joint_positions({{"left_e1": q0["left_e1"] + 0.2}}, raw=True)
        rospy.sleep(3.0)
        q3 = limb.joint_angles()
        result(q0=q0, target=target, q1=q1, q2=q2, q3=q3, elapsed=elapsed, calls=calls[0], vmax=vmax[0])
        """,
    )
    names = list(br.baxter.arm("left").joint_names)
    err = max(abs(r["q1"][n] - r["target"][n]) for n in names)
    assert err < 0.01
    cap = ratio * br.baxter.arm("left").velocity_limits[0]
    t_cap = d / cap  # the time the speed cap alone allows
    # the SDK's own first-order filter (0.012488 per call at its 100 Hz) until within its threshold,
    # at the loop rate measured in the client
    rate = r["calls"] / r["elapsed"]
    n_filter = math.log(0.008726646 / d) / math.log(0.98751)
    expected = t_cap / 0.95 + emulation.SERVO_RAMP + n_filter / rate + 5 * emulation.SERVO_TAU
    warnings.warn(
        f"{sim.backend}: largest joint speed {r['vmax']:.4f} rad/s for a cap of {cap:g}", stacklevel=1
    )
    assert r["vmax"] <= cap * (
        1 + OVERSHOOT[sim.backend]
    )  # never faster than the ratio (kinematic: at any time)
    assert 0.95 * t_cap <= r["elapsed"] <= 2.0 * expected, (r["elapsed"], t_cap, expected)
    assert max(abs(r["q2"][n] - r["q0"][n]) for n in names) < 0.01
    assert abs(r["q3"]["left_e1"] - r["q0"]["left_e1"] - 0.2) < 0.01
    assert max(abs(r["q3"][n] - r["q0"][n]) for n in names if n != "left_e1") < 0.01


def test_velocity_subset_torque_refusal_and_per_limb_timeouts(sim: Sim, sdk: Path) -> None:
    still = {"kinematic": 1e-3, "mujoco": 5e-3}[sim.backend]  # rad: a held joint (MuJoCo: servo coupling)
    r = run_client(
        sim,
        sdk,
        """
        baxter_interface.RobotEnable().enable()
        left, right = baxter_interface.Limb("left"), baxter_interface.Limb("right")
        left.exit_control_mode(); right.exit_control_mode()
        rospy.sleep(0.5)
        q0 = left.joint_angles()
        rate = rospy.Rate(100)
        for _ in range(50):  # a subset: only s0 moves, the others hold
            left.set_joint_velocities({"left_s0": 0.2})
            rate.sleep()
        left.exit_control_mode()
        rospy.sleep(0.5)
        q1 = left.joint_angles()
        for _ in range(50):
            left.set_joint_torques({n: 0.0 for n in left.joint_names()})
            rate.sleep()
        rospy.sleep(0.5)
        q2 = left.joint_angles()
        # per-limb timeouts: left 5 s, right the default 0.2 s; one velocity command each
        left.set_command_timeout(5.0)
        rospy.sleep(0.5)
        left.set_joint_velocities({n: 0.02 for n in left.joint_names()})
        right.set_joint_velocities({n: 0.02 for n in right.joint_names()})
        rospy.sleep(1.0)
        vl = max(abs(v) for v in left.joint_velocities().values())
        vr = max(abs(v) for v in right.joint_velocities().values())
        left.exit_control_mode(); right.exit_control_mode()
        result(q0=q0, q1=q1, q2=q2, vl=vl, vr=vr)
        """,
    )
    names = list(br.baxter.arm("left").joint_names)
    assert r["q1"]["left_s0"] - r["q0"]["left_s0"] > 0.05
    assert max(abs(r["q1"][n] - r["q0"][n]) for n in names[1:]) < still
    assert max(abs(r["q2"][n] - r["q1"][n]) for n in names) < still  # torque mode: held
    assert r["vl"] == pytest.approx(0.02, rel=STEADY[sim.backend]) and r["vr"] < REST[sim.backend]


SPRING = {"s0": 10.0, "s1": 15.0, "e0": 5.0, "e1": 5.0, "w0": 3.0, "w1": 2.0, "w2": 1.5}  # Rethink's defaults
DAMPING = {"s0": 2.0, "s1": 2.0, "e0": 1.0, "e1": 1.0, "w0": 0.3, "w1": 0.1, "w2": 0.05}  # ours (settles)


def test_set_joint_torques_spring_law(sim: Sim, sdk: Path) -> None:
    """A joint spring law (Rethink's joint_torque_springs.py's, with its default stiffness) through
    ``Limb.set_joint_torques`` at 200 Hz: on MuJoCo the arm settles at the springs' rest (gravity
    compensated, so no static sag); on the kinematic backend torque mode is refused and the arm holds."""
    r = run_client(
        sim,
        sdk,
        f"""
        spring, damping = {SPRING!r}, {DAMPING!r}
        baxter_interface.RobotEnable().enable()
        limb = baxter_interface.Limb("left")
        limb.exit_control_mode()
        rospy.sleep(0.5)
        names = limb.joint_names()
        q0 = limb.joint_angles()
        rest = dict(q0); rest["left_s0"] += 0.15; rest["left_e1"] += 0.15
        rate = rospy.Rate(200)
        vmax = 0.0
        t_end = time.time() + 6.0
        while time.time() < t_end:
            q, v = limb.joint_angles(), limb.joint_velocities()
            vmax = max(vmax, max(abs(x) for x in v.values()))
            limb.set_joint_torques(
                {{n: spring[n[-2:]] * (rest[n] - q[n]) - damping[n[-2:]] * v[n] for n in names}}
            )
            rate.sleep()
        q1 = limb.joint_angles()
        rospy.sleep(1.0)  # the commands stop: after the timeout the arm holds in position mode
        q2 = limb.joint_angles()
        limb.exit_control_mode()
        result(q0=q0, rest=rest, q1=q1, q2=q2, vmax=vmax)
        """,
    )
    names = list(br.baxter.arm("left").joint_names)
    err = max(abs(r["q1"][n] - r["rest"][n]) for n in names)
    moved = max(abs(r["q1"][n] - r["q0"][n]) for n in names)
    warnings.warn(
        f"{sim.backend}: spring law: {err:.4f} rad from the rest, {moved:.4f} rad moved, peak {r['vmax']:.3f} rad/s",
        stacklevel=1,
    )
    if sim.backend == "mujoco":
        assert err < 0.03, err  # at the springs' rest (0.15 rad away from the start)
        vmax = br.baxter.arm("left").velocity_limits
        assert r["vmax"] < float(vmax.min())  # a spring law well within Baxter's speeds
    else:
        assert moved < 1e-9  # refused: held
    assert max(abs(r["q2"][n] - r["q1"][n]) for n in names) < 5e-3  # then held


# ---- analog I/O, the IK service --------------------------------------------------------------------------
def test_analog_io(sim: Sim, sdk: Path) -> None:
    """analog_io_rampup.py's use of AnalogIO (the torso fan 0 -> 100 -> 0), and an input refusing output."""
    r = run_client(
        sim,
        sdk,
        """
        import errno
        fan = baxter_interface.AnalogIO("torso_fan")
        out = {"start": fan.state(), "fan_output": fan.is_output(), "ramp": []}
        for i in list(range(0, 101, 10)) + list(range(100, -1, -10)):
            fan.set_output(i)  # waits (2 s at most) until the state says so
            out["ramp"].append(fan.state())
        rng = baxter_interface.AnalogIO("left_hand_range")
        out["range"], out["range_output"] = rng.state(), rng.is_output()
        try:
            rng.set_output(5)
            out["refused"] = False
        except IOError as e:
            out["refused"] = e.errno == errno.EACCES
        out["wheel"] = baxter_interface.AnalogIO("left_wheel").state()
        result(**out)
        """,
    )
    assert r["start"] == 0.0 and r["fan_output"] is True
    assert r["ramp"] == [float(v) for v in [*range(0, 101, 10), *range(100, -1, -10)]]
    assert r["range"] == 65535.0 and r["range_output"] is False and r["refused"] is True
    assert r["wheel"] == 0.0


def test_ik_service_seed_modes(sim: Sim, sdk: Path) -> None:
    """SolvePositionIK through rospy's ServiceProxy (as ik_service_client.py calls it): the current
    endpoint pose from the current angles (SEED_CURRENT), a user seed, and an unreachable pose."""
    r = run_client(
        sim,
        sdk,
        """
        import struct
        from geometry_msgs.msg import PoseStamped, Pose, Point, Quaternion
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header
        from baxter_core_msgs.srv import SolvePositionIK, SolvePositionIKRequest
        ns = "ExternalTools/left/PositionKinematicsNode/IKService"
        rospy.wait_for_service(ns, 10.0)
        iksvc = rospy.ServiceProxy(ns, SolvePositionIK)
        limb = baxter_interface.Limb("left")
        rospy.sleep(0.5)
        p = limb.endpoint_pose()
        q = limb.joint_angles()
        hdr = Header(stamp=rospy.Time.now(), frame_id="base")
        here = PoseStamped(header=hdr, pose=Pose(position=Point(*p["position"]), orientation=Quaternion(*p["orientation"])))
        moved = PoseStamped(header=hdr, pose=Pose(position=Point(p["position"].x - 0.05, p["position"].y, p["position"].z), orientation=Quaternion(*p["orientation"])))
        far = PoseStamped(header=hdr, pose=Pose(position=Point(5.0, 0.0, 0.0), orientation=Quaternion(0, 0, 0, 1)))
        out = {"q": q}
        for label, poses, mode, seeds in (
            ("auto", [here, moved, far], SolvePositionIKRequest.SEED_AUTO, []),
            ("current", [moved], SolvePositionIKRequest.SEED_CURRENT, []),
            ("user", [moved], SolvePositionIKRequest.SEED_USER, [JointState(name=list(q), position=list(q.values()))]),
            ("user_missing", [moved], SolvePositionIKRequest.SEED_USER, []),
            ("other_frame", [PoseStamped(header=Header(frame_id="world"), pose=here.pose)], 0, []),
        ):
            req = SolvePositionIKRequest(pose_stamp=poses, seed_angles=seeds, seed_mode=mode)
            resp = iksvc(req)
            out[label] = {
                "valid": list(resp.isValid),
                "type": list(struct.unpack("<%dB" % len(resp.result_type), resp.result_type)),
                "joints": [dict(zip(j.name, j.position)) for j in resp.joints],
            }
        out["target"] = [list(p["position"]), list(p["orientation"])]
        result(**out)
        """,
    )
    arm = br.baxter.arm("left", "electric_gripper")  # the endpoint the node reports and solves for
    names = list(arm.joint_names)
    auto = r["auto"]
    assert auto["valid"] == [True, True, False] and auto["type"] == [2, 2, 0] and auto["joints"][2] == {}
    # the current pose from the current angles: the current angles
    assert max(abs(auto["joints"][0][n] - r["q"][n]) for n in names) < 1e-4
    target = np.array(r["target"][0]) + [-0.05, 0.0, 0.0]  # 5 cm in: the neutral pose is stretched
    for label in ("auto", "current", "user"):
        k = 1 if label == "auto" else 0
        q = np.array([r[label]["joints"][k][n] for n in names])
        T = arm.fk(q, frame="body")
        np.testing.assert_allclose(T[:3, 3], target, atol=1e-5)
    assert r["current"]["type"] == [2] and r["user"]["type"] == [1]
    assert r["user_missing"] == {"valid": [False], "type": [0], "joints": [{}]}
    assert r["other_frame"]["valid"] == [False]


def test_cameras_refused_clearly(sim: Sim, sdk: Path) -> None:
    r = run_client(
        sim,
        sdk,
        """
        cam = baxter_interface.CameraController("left_hand_camera")  # listed, as on the robot
        try:
            cam.open()
            out = {"opened": True}
        except OSError as e:
            out = {"opened": False, "errno": e.errno, "text": str(e)}
        cam.close()  # not open: accepted
        out["closed"] = True
        result(**out)
        """,
    )
    assert r == {"opened": False, "errno": 19, "text": "[Errno 19] Failed to open camera", "closed": True}


def test_rethinks_ik_service_client(sim: Sim, sdk: Path) -> None:
    """Rethink's ik_service_client.py (syntax fixes only) finds a solution for its own sample pose."""
    for side in ("left", "right"):
        p = _script(sim, sdk, "ik_service_client.py", "--limb", side)
        try:
            text, _ = p.communicate(timeout=HANG)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
        assert p.returncode == 0, text
        assert "SUCCESS - Valid Joint Solution Found from Seed Type:" in text, text
        assert "IK Joint Solution" in text and f"{side}_s0" in text


#: Rethink's joint trajectory action server started as its joint_trajectory_action_server.py does, but
#: with the dynamic_reconfigure server (whose config module catkin generates from
#: cfg/PositionJointTrajectoryActionServer.cfg) replaced by that file's defaults, and the rate an int
#: (the server publishes it as std_msgs/UInt16; Python 3's struct refuses a float).
JTA_SERVER = """
import os, sys
sys.path.append(os.path.join(os.getcwd(), "joint_trajectory_action"))  # Python 2's relative `import bezier`
import rospy
from joint_trajectory_action.joint_trajectory_action import JointTrajectoryActionServer

class Defaults:
    config = {"goal_time": 0.1, "stopped_velocity_tolerance": 0.25}
    for side in ("left", "right"):
        for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"):
            config[side + "_" + j + "_goal"] = -1.0
            config[side + "_" + j + "_trajectory"] = 0.2

rospy.init_node("rsdk_position_joint_trajectory_action_server_left")
server = JointTrajectoryActionServer("left", Defaults(), 100, "position")
rospy.on_shutdown(server.clean_shutdown)
print("Running. Ctrl-c to quit", flush=True)
rospy.spin()
"""


def test_rethinks_joint_trajectory_action_server_and_client(sim: Sim, sdk: Path) -> None:
    """Rethink's own JointTrajectoryActionServer (position mode) on the node, and their
    joint_trajectory_client.py (unmodified): the arm ends at the client's last point."""
    missing = sdk / "control_msgs.missing"
    if missing.exists() or not (sdk / JTA).exists():
        pytest.skip(
            "the joint trajectory action needs Debian's python3-actionlib, python3-actionlib-msgs and "
            f"python3-trajectory-msgs, and Rethink's joint_trajectory_action at {SDK_SRC}: "
            + (missing.read_text(encoding="utf-8") if missing.exists() else "absent")
        )
    (sdk / "jta_server.py").write_text(JTA_SERVER, encoding="utf-8")
    server = _script(sim, sdk, "jta_server.py")
    out = Output(server)
    try:
        _wait(lambda: "Running" in out.text or server.poll() is not None, HANG, "the action server")
        assert server.poll() is None, out.text
        client = _script(sim, sdk, "joint_trajectory_client.py", "--limb", "left")
        text, _ = client.communicate(timeout=HANG)
        time.sleep(1.0)
        q = sim.q("left")
    finally:
        for p in [server] + ([client] if "client" in locals() else []):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    assert client.returncode == 0 and "Exiting - Joint Trajectory Action Test Complete" in text, text
    # The server's own end check (every joint below 0.25 rad/s at 0.1 s past the trajectory's end)
    # is a wall-clock one: on a loaded host the joint states and commands arrive late and it can fail
    # although the trajectory was executed; either verdict ends the trajectory, the arm's end decides.
    done = "Joint Trajectory Action Succeeded for left arm" in out.text
    late = "Exceeded Max Goal Velocity Threshold for left arm" in out.text
    assert done or late, out.text[-3000:]
    if late:
        warnings.warn(
            f"{sim.backend}: the server judged the arm still moving 0.1 s after the end", stacklevel=1
        )
    last = 1.25 * np.array([-0.11, -0.62, -1.15, 1.32, 0.80, 1.27, 2.39])  # the client's last point
    warnings.warn(f"{sim.backend}: trajectory end error {np.abs(q - last).max():.4f} rad", stacklevel=1)
    assert np.abs(q - last).max() < 0.02


# ---- gripper, head, navigator, digital I/O ----------------------------------------------------------------
def test_gripper_head_navigator_and_digital_io(sim: Sim, sdk: Path) -> None:
    r = run_client(
        sim,
        sdk,
        """
        out = {}
        g = baxter_interface.Gripper("left", CHECK_VERSION)
        out["type"] = g.type()
        out["refused_uncalibrated"] = g.command_position(50.0) is False
        g.calibrate()
        out["calibrated"] = g.calibrated()
        g.close(block=True); out["closed"] = g.position()
        g.open(block=True); out["opened"] = g.position()
        g.set_moving_force(30.0)
        g.command_position(40.0, block=True); out["forty"] = g.position()
        h = baxter_interface.Head()
        h.set_pan(0.5, speed=1.0, timeout=10.0); out["pan"] = h.pan()
        h.command_nod(); out["nod"] = True
        nav = baxter_interface.Navigator("left")
        out["nav"] = [nav.button0, nav.button1, nav.button2, nav.wheel]
        light = baxter_interface.DigitalIO("left_inner_light")
        light.set_output(True, timeout=5.0); out["light"] = light.state
        import baxter_dataflow  # (the navigator's state is another topic: it may arrive after the light's)
        out["nav_light"] = baxter_dataflow.wait_for(lambda: nav.inner_led, timeout=5.0, raise_on_error=False)
        light.set_output(False, timeout=5.0)
        result(**out)
        """,
    )
    assert r["type"] == "electric" and r["refused_uncalibrated"] and r["calibrated"]
    dead_zone = emulation.GRIPPER_PARAMETERS["dead_zone"]
    assert r["closed"] < dead_zone and r["opened"] > 100 - dead_zone and abs(r["forty"] - 40) < dead_zone
    assert abs(r["pan"] - 0.5) < 0.1396263401  # the SDK's HEAD_PAN_ANGLE_TOLERANCE
    assert r["nav"] == [False, False, False, 0] and r["light"] is True and r["nav_light"] is True


# ---- joint_state_publish_rate ------------------------------------------------------------------------------
def test_joint_state_publish_rate(sim: Sim) -> None:
    from baxter_redundancy.ros import RospyTransport

    tr = RospyTransport()
    pub = tr.advertise(msgs.JOINT_STATE_PUBLISH_RATE, msgs.TYPES["uint16"])
    try:
        time.sleep(1.0)
        pub({"data": 20})
        time.sleep(1.0)
        t0 = time.monotonic()
        time.sleep(3.0)
        with sim.lock:
            stamps = [_stamp(m) for a, m in sim.js if a >= t0]
    finally:
        pub({"data": 100})
        time.sleep(0.5)
        tr.close()
    period = float(np.median(np.diff(stamps)))
    assert period == pytest.approx(1 / 20, rel=0.1)


def _stamp(m: dict) -> float:
    st = m["header"]["stamp"]
    return st["secs"] + 1e-9 * st["nsecs"]


# ---- Rethink's examples, unmodified but for the syntax fixes --------------------------------------------
def _script(sim: Sim, sdk: Path, name: str, *args: str) -> subprocess.Popen:
    if not (sdk / name).exists():
        pytest.skip(f"optional cross-check: Rethink's {name} is absent at {EXAMPLES}")
    return subprocess.Popen(
        [sys.executable, str(sdk / name), *args],
        env=_client_env(sim, sdk),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=sdk,
    )


class Output:
    """A process's output, read on a thread."""

    def __init__(self, p: subprocess.Popen) -> None:
        self.p, self.text = p, ""
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:  # type: ignore[union-attr]
            self.text += line


def _interrupt(p: subprocess.Popen, out: Output) -> int:
    p.send_signal(signal.SIGINT)
    try:
        return p.wait(HANG)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        pytest.fail(f"did not end after SIGINT:\n{out.text[-3000:]}")


SIGINT_GUARD = 120.0  # s: hang guard of an example's clean exit after Ctrl-C (it moves to neutral first)


def test_rethinks_joint_velocity_wobbler(sim: Sim, sdk: Path) -> None:
    """Wobble 3 s, then Ctrl-C: the example's shutdown hook resets the modes and moves to neutral.

    rospy runs that hook inside the SIGINT handler; a Ctrl-C that lands while the main thread is
    inside ``publish`` deadlocks on the publisher's lock (rospy's, on the robot too). Such an
    attempt (no exit within the guard) is retried, with a warning, up to three attempts.
    """
    for attempt in range(3):
        p = _script(sim, sdk, "joint_velocity_wobbler.py")
        out = Output(p)
        try:
            _wait(lambda p=p, out=out: "Wobbling" in out.text or p.poll() is not None, HANG, "the wobbler")
            assert p.poll() is None, out.text
            t0 = time.monotonic()
            time.sleep(3.0)
            with sim.lock:
                moving = [max(abs(v) for v in m["velocity"]) for a, m in sim.js if a >= t0]
            p.send_signal(signal.SIGINT)
            code = p.wait(SIGINT_GUARD)
            break
        except subprocess.TimeoutExpired:
            warnings.warn(
                f"attempt {attempt + 1}: the wobbler did not exit {SIGINT_GUARD:g} s after SIGINT "
                f"(rospy's shutdown hook deadlocked in the signal handler?):\n{out.text[-500:]}",
                stacklevel=1,
            )
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    else:
        pytest.fail("the wobbler never exited after SIGINT in 3 attempts")
    assert max(moving) > 0.01, out.text
    assert "Exiting example" in out.text and code == 0, out.text[-3000:]


def test_rethinks_joint_position_waypoints(sim: Sim, sdk: Path) -> None:
    from baxter_redundancy.ros import RospyTransport

    tr = RospyTransport()
    nav = tr.advertise(msgs.navigator_topic("left"), msgs.TYPES["navigator"])
    cmd = tr.advertise(msgs.joint_command_topic("left"), msgs.TYPES["command"])
    names = list(br.baxter.arm("left").joint_names)

    def press(button: int) -> None:
        for down in (True, False):
            buttons = [down and b == button for b in range(3)]
            nav({"button_names": ["0", "1", "2"], "buttons": buttons, "wheel": 0, "lights": [False, False]})
            time.sleep(0.3)

    p = _script(sim, sdk, "joint_position_waypoints.py", "--limb", "left", "--speed", "0.5")
    out = Output(p)
    try:
        _wait(lambda: "Press Navigator 'Rethink'" in out.text or p.poll() is not None, HANG, "recording")
        assert p.poll() is None, out.text
        time.sleep(1.0)
        wp1 = sim.q("left")
        press(0)
        for _ in range(100):  # the arm moved by hand (here: a velocity command)
            cmd({"mode": 2, "command": [0.1, 0, 0, 0, 0, 0, 0.2], "names": names})
            time.sleep(0.01)
        time.sleep(0.5)
        press(0)
        wp2 = sim.q("left")
        t_play = time.monotonic()
        press(2)
        _wait(lambda: "loop #2" in out.text or p.poll() is not None, HANG, "two playback loops")
    finally:
        code = _interrupt(p, out) if p.poll() is None else p.returncode
        tr.close()
    assert out.text.count("Waypoint Recorded") == 2, out.text
    assert "loop #2" in out.text, out.text[-3000:]
    # the playback went back to the first waypoint, within the example's accuracy (the SDK's threshold)
    with sim.lock:
        played = [m for a, m in sim.js if a >= t_play]
    qs = np.array([[m["position"][m["name"].index(n)] for n in names] for m in played])
    assert np.abs(wp2 - wp1).max() > 0.05  # the waypoints differ
    assert np.abs(qs - wp1).max(axis=1).min() < 0.008726646 + 1e-3
    assert code == 0, out.text[-3000:]
